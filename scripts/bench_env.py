"""Steps per second of ``ARoS/ReachGrasp-v0`` on one CPU core.

Runs the raw environment (no Gymnasium wrappers; ``--wrapped`` adds the ones ``gymnasium.make``
puts around it) with uniformly random actions, resetting on episode end, and reports the best
and median of ``--repeats`` timed runs (the best is the least disturbed by other processes).

    python scripts/bench_env.py --steps 5000 --repeats 5
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import gymnasium
import numpy as np

from aros_sim.envs import REACH_GRASP_ID
from aros_sim.envs.reach_grasp import ReachGraspEnv


def run(env: gymnasium.Env, steps: int, seed: int) -> float:
    """Steps per second over ``steps`` steps with random actions (resets included)."""
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, (steps, 11)).astype(np.float32)
    env.reset(seed=seed)
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="steps per timed run")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs")
    parser.add_argument("--frame-skip", type=int, default=10, help="physics steps per action")
    parser.add_argument("--obstacles", type=int, default=0, help="number of obstacles")
    parser.add_argument("--wrapped", action="store_true", help="use gymnasium.make's wrappers")
    parser.add_argument("--core", type=int, default=0, help="CPU core to pin to (-1: no pin)")
    args = parser.parse_args(argv)

    if args.core >= 0 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    kwargs = {"frame_skip": args.frame_skip, "n_obstacles": args.obstacles}
    if args.wrapped:
        env = gymnasium.make(REACH_GRASP_ID, **kwargs)
        dt = env.unwrapped.dt
    else:
        env = ReachGraspEnv(**kwargs)
        dt = env.dt
    run(env, min(500, args.steps), seed=99)  # warm-up
    rates = [run(env, args.steps, seed=k) for k in range(args.repeats)]
    env.close()
    best, median = max(rates), statistics.median(rates)
    sys.stdout.write(
        f"{REACH_GRASP_ID} frame_skip={args.frame_skip} ({1 / dt:.0f} Hz control), "
        f"obstacles={args.obstacles}, wrapped={args.wrapped}, core={args.core}: "
        f"best {best:,.0f} steps/s, median {median:,.0f} steps/s "
        f"({best * args.frame_skip:,.0f} physics steps/s) over {args.repeats} x {args.steps}\n"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
