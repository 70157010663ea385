"""Write planner demonstrations of ``ARoS/ReachGrasp-v0`` for N seeds to one ``.npz`` dataset.

For each seed the environment is reset, the planner's human-like demonstration is planned for
that episode (:meth:`aros_sim.envs.reach_grasp.ReachGraspEnv.expert_demo`) and played back in
physics; every transition is recorded, and whether the episode succeeded in physics. Episodes
whose planning fails are skipped and listed; plans that converged but that the planner's
MuJoCo verification flagged are kept (``plan_verified`` says which) unless
``--verified-only``.

    python scripts/make_demos.py --seeds 0-9 --out demos/reach_grasp.npz

Dataset layout (flat over all transitions, ``episode_id`` says which episode each belongs to;
``observations`` holds each transition's observation *before* the action, and
``next_observations`` the one after):

| key | shape | dtype |
|---|---|---|
| observations, next_observations | (N, 54 + 3 obstacles) | float32 |
| actions | (N, 11) | float32 |
| rewards | (N,) | float32 |
| terminations, truncations | (N,) | bool |
| episode_id | (N,) | int32 |
| stage | (N,) | str: reach, close, lift, hold |
| seeds, episode_success, episode_length, plan_cpu_s, plan_verified | (episodes,) | |
| metadata | () | str, JSON: env id, kwargs, planner settings, versions, skipped seeds |
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

import aros_sim
from aros_sim.envs import REACH_GRASP_ID
from aros_sim.envs.reach_grasp import ReachGraspEnv
from aros_sim.scenario import Settings

log = logging.getLogger("make_demos")


def parse_seeds(text: str) -> list[int]:
    """``"0-9"``, ``"3,5,8"`` or a mix: ``"0-4,10"``."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-", 1)
            seeds.extend(range(int(a), int(b) + 1))
        elif part:
            seeds.append(int(part))
    if not seeds:
        raise argparse.ArgumentTypeError(f"no seeds in {text!r}")
    return seeds


def record_episode(
    env: ReachGraspEnv, seed: int, settings: Settings, accept_unverified: bool
) -> dict | None:
    """One planned demonstration played back; None if it cannot be planned."""
    obs, _ = env.reset(seed=seed)
    demo = env.expert_demo(settings=settings, accept_unverified=accept_unverified)
    if not demo.usable:
        log.warning("seed %d: no plan (%s)", seed, demo.message)
        return None
    out = {k: [] for k in ("obs", "next", "act", "rew", "term", "trunc", "stage")}
    success = False
    for k, action in enumerate(demo.actions):
        nxt, reward, terminated, _, info = env.step(action)
        truncated = k == len(demo.actions) - 1 and not terminated
        for key, value in zip(
            out,
            (obs, nxt, action, reward, terminated, truncated, demo.labels[k]),
            strict=True,
        ):
            out[key].append(value)
        obs = nxt
        success = bool(info["is_success"])
        if terminated:
            break
    out["success"] = success
    out["plan_cpu_s"] = demo.plan_cpu_s
    out["verified"] = demo.verified
    log.info(
        "seed %d: %d steps, success=%s, plan %.2f s CPU, %d saturated actions",
        seed, len(out["act"]), success, demo.plan_cpu_s, demo.saturated,
    )  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=parse_seeds, default=parse_seeds("0-9"))
    parser.add_argument("--out", type=Path, default=Path("demos/reach_grasp.npz"))
    parser.add_argument("--obstacles", type=int, default=0, help="obstacles per episode")
    parser.add_argument("--duration", type=float, default=Settings().duration_s,
                        help="movement duration T [s]")  # fmt: skip
    parser.add_argument("--verified-only", action="store_true",
                        help="skip plans that the planner's MuJoCo verification flags")  # fmt: skip
    parser.add_argument("-v", "--verbose", action="store_true")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")  # fmt: skip

    kwargs = {"n_obstacles": args.obstacles}
    env = ReachGraspEnv(**kwargs)
    settings = Settings(duration_s=args.duration)
    episodes, seeds, skipped = [], [], []
    t0 = time.perf_counter()
    for seed in args.seeds:
        ep = record_episode(env, seed, settings, not args.verified_only)
        if ep is None:
            skipped.append(seed)
            continue
        episodes.append(ep)
        seeds.append(seed)
    env.close()
    if not episodes:
        sys.stderr.write(f"error: no demonstration could be planned (seeds {args.seeds})\n")
        return 1

    def cat(key: str, dtype) -> np.ndarray:  # noqa: ANN001
        return np.concatenate([np.asarray(ep[key], dtype=dtype) for ep in episodes])

    lengths = np.array([len(ep["act"]) for ep in episodes], dtype=np.int32)
    metadata = {
        "env_id": REACH_GRASP_ID,
        "env_kwargs": kwargs,
        "settings": dataclasses.asdict(settings),
        "aros_sim_version": aros_sim.__version__,
        "skipped_seeds": skipped,
        "control_dt_s": env.dt,
        "wall_s": round(time.perf_counter() - t0, 2),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        args.out,
        observations=cat("obs", np.float32),
        next_observations=cat("next", np.float32),
        actions=cat("act", np.float32),
        rewards=cat("rew", np.float32),
        terminations=cat("term", bool),
        truncations=cat("trunc", bool),
        stage=cat("stage", str),
        episode_id=np.repeat(np.arange(len(episodes), dtype=np.int32), lengths),
        seeds=np.array(seeds, dtype=np.int64),
        episode_success=np.array([ep["success"] for ep in episodes]),
        episode_length=lengths,
        plan_cpu_s=np.array([ep["plan_cpu_s"] for ep in episodes]),
        plan_verified=np.array([ep["verified"] for ep in episodes]),
        metadata=np.array(json.dumps(metadata)),
    )
    n_ok = sum(ep["success"] for ep in episodes)
    sys.stdout.write(
        f"wrote {args.out}: {len(episodes)} episodes ({n_ok} successful), {lengths.sum()} "
        f"transitions; skipped seeds: {skipped or 'none'}\n"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
