"""Steps per second of ``ARoS/ReachGrasp-v0`` on one CPU core.

Runs the raw environment (no Gymnasium wrappers; ``--wrapped`` adds the ones ``gymnasium.make``
puts around it) and reports the best and median of ``--repeats`` timed runs (the best is the
least disturbed by other processes), in wall-clock time and in the process's own CPU time
(which leaves out the time other processes took the core: the number to compare on a shared
machine). Actions: uniformly random (``--policy random``, resetting
on episode end: the arm thrashes at full speed into its limits and the table), zero
(``--policy zero``: the arm holds still), or the expert demonstrations of a dataset written by
``scripts/make_demos.py`` replayed from their seeds (``--demos PATH``: reaching, grasping and
lifting, a learning workload).

    python scripts/bench_env.py --steps 5000 --repeats 5
    python scripts/bench_env.py --demos demos/reach_grasp.npz
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import gymnasium
import numpy as np

from aros_sim.envs import REACH_GRASP_ID
from aros_sim.envs.reach_grasp import ReachGraspEnv


def run(env: gymnasium.Env, steps: int, seed: int, policy: str) -> tuple[float, float]:
    """Steps per wall-clock second and per CPU second over ``steps`` steps (resets included)."""
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, (steps, 11)).astype(np.float32)
    if policy == "zero":
        actions[:] = 0.0
    env.reset(seed=seed)
    start, cpu = time.perf_counter(), time.process_time()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start), steps / (time.process_time() - cpu)


def replay(env: gymnasium.Env, demos: Path) -> tuple[float, float]:
    """Steps per wall-clock and per CPU second replaying every demonstration of a dataset once
    (resets included)."""
    data = np.load(demos)
    actions, episode = data["actions"], data["episode_id"]
    start, cpu = time.perf_counter(), time.process_time()
    for k, seed in enumerate(data["seeds"]):
        env.reset(seed=int(seed))
        for a in actions[episode == k]:
            env.step(a)
    n = len(actions)
    return n / (time.perf_counter() - start), n / (time.process_time() - cpu)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="steps per timed run")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs")
    parser.add_argument("--frame-skip", type=int, default=10, help="physics steps per action")
    parser.add_argument("--obstacles", type=int, default=0, help="number of obstacles")
    parser.add_argument("--wrapped", action="store_true", help="use gymnasium.make's wrappers")
    parser.add_argument("--core", type=int, default=0, help="CPU core to pin to (-1: no pin)")
    parser.add_argument("--policy", choices=("random", "zero"), default="random")
    parser.add_argument("--controller", choices=("native", "python"), default="native")
    parser.add_argument("--demos", type=Path, help="replay this demonstration dataset instead")
    args = parser.parse_args(argv)

    if args.core >= 0 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    kwargs = {
        "frame_skip": args.frame_skip,
        "n_obstacles": args.obstacles,
        "controller": args.controller,
    }
    if args.wrapped:
        env = gymnasium.make(REACH_GRASP_ID, **kwargs)
        dt = env.unwrapped.dt
    else:
        env = ReachGraspEnv(**kwargs)
        dt = env.dt
    run(env, min(500, args.steps), seed=99, policy="random")  # warm-up
    if args.demos is not None:
        runs = [replay(env, args.demos) for _ in range(args.repeats)]
        steps, policy = len(np.load(args.demos)["actions"]), f"replay of {args.demos}"
    else:
        runs = [run(env, args.steps, seed=k, policy=args.policy) for k in range(args.repeats)]
        steps, policy = args.steps, args.policy
    env.close()
    rates, cpu_rates = [r for r, _ in runs], [c for _, c in runs]
    best, median = max(rates), statistics.median(rates)
    cpu_best, cpu_median = max(cpu_rates), statistics.median(cpu_rates)
    sys.stdout.write(
        f"{REACH_GRASP_ID} frame_skip={args.frame_skip} ({1 / dt:.0f} Hz control), "
        f"controller={args.controller}, obstacles={args.obstacles}, wrapped={args.wrapped}, "
        f"core={args.core}, "
        f"actions: {policy}, {args.repeats} x {steps} steps: wall clock best {best:,.0f} "
        f"median {median:,.0f} steps/s; per CPU second (time not taken by other processes) "
        f"best {cpu_best:,.0f} median {cpu_median:,.0f} steps/s "
        f"({cpu_best * args.frame_skip:,.0f} physics steps/s); "
        f"load average {os.getloadavg()[0]:.2f}\n"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
