"""Randomised sweeps: many scenes planned, executed and judged in physics, in parallel.

Each scene puts one object on the table within the right arm's reach (or a wheel in the
human partner's hand), adds box and cylinder obstacles between the robot and it, and asks
for reach-to-grasp, transport to a free spot on the table (the wheel from the partner: onto
the near axle, the paper's P3) and return home. Scenes come from
``numpy.random.default_rng([seed, index])``, so a sweep is deterministic for its seed,
whatever the number of workers. Workers are local processes, or Ray tasks with ``ray``.

Human-likeness per movement: the measures of :mod:`aros_sim.metrics` (movement units, the
normalised jerk of the palm path, path length, straight distance, peak / mean palm speed,
the largest joint speed), as ``result.json`` has them; the summary gives their median and
90th percentile per movement type.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import os
import shutil
import signal
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from aros_sim import names
from aros_sim.errors import ArosError, ScenarioError
from aros_sim.metrics import MEASURES, attach_human_likeness
from aros_sim.model import ArmIndex
from aros_sim.objects import COLUMN_RADIUS
from aros_sim.outputs import json_safe
from aros_sim.scenario import (
    AUTO,
    MovementSpec,
    ObjectSpec,
    ObstacleSpec,
    Scenario,
    Settings,
)

LOG = logging.getLogger(__name__)

TABLE_TOP = 0.900
# Where targets go: the right half of the table, clear of the base and its axles [m].
TARGET_X, TARGET_Y = (-0.72, -0.48), (0.38, 0.65)
PLACE_X, PLACE_Y = (-0.66, -0.46), (0.40, 0.70)
HANDOVER_X, HANDOVER_Y, HANDOVER_Z = (-0.66, -0.55), (0.30, 0.45), (1.18, 1.28)
SHOULDER = np.array([0.0, 0.39, 1.5])
# The room the request gesture's open hand takes around the hand-over place [m].
REQUEST_ROOM = 0.15
# The partner starts this far beyond the hand-over place, on its side of the table [m].
PARTNER_START = np.array([-0.35, 0.0, -0.05])
HANDOVER_SLOT = "wheel1_slot"  # where a wheel taken from the partner goes
# Slot insertions: every third scene (scenes 0, 3, 6, ...: at least a third of any sweep),
# a piece lying beside the base on either side.
INSERTION_EVERY = 3
INSERTION_SLOTS = {"wheel": ("wheel1_slot", "wheel2_slot"), "nut": ("nut1_slot", "nut2_slot"),
                   "column": ("red_column_slot", "green_column_slot", "magenta_column_slot")}
INSERT_X, INSERT_Y = (-0.72, -0.45), (0.38, 0.62)  # the right side; mirrored for the left
INSERT_CARRY_S = 3.0  # the embedded sequence's carries
HANDOVER_CARRY_S = 3.0  # its carry (as in the embedded sequence's P3) [s]


def _target(rng: np.random.Generator) -> ObjectSpec:
    kind = str(rng.choice(["wheel", "nut", "box", "cylinder"]))
    x, y = rng.uniform(*TARGET_X), rng.uniform(*TARGET_Y)
    if kind == "wheel":
        return ObjectSpec("target", "wheel", (x, y, TABLE_TOP + 0.02))
    if kind == "nut":
        return ObjectSpec("target", "nut", (x, y, TABLE_TOP + 0.02))
    if kind == "box":
        w, h = rng.uniform(0.045, 0.065), rng.uniform(0.05, 0.08)
        yaw = float(rng.uniform(0, 90))
        return ObjectSpec("target", "box", (x, y, TABLE_TOP + h / 2), (0, 0, yaw), (w, w, h),
                          0.2)
    d, h = rng.uniform(0.045, 0.065), rng.uniform(0.05, 0.08)
    return ObjectSpec("target", "cylinder", (x, y, TABLE_TOP + h / 2), size=(d, h), mass=0.2)


def insertion_scenario(seed: int, index: int, rng: np.random.Generator) -> Scenario:
    """A slot insertion: a wheel, nut or column lying anywhere on the table beside the base
    (on either arm's side), into a random slot of its kind, the arm and the grip chosen by
    the planner (``arm = "auto"``, no grip), then home."""
    kind = str(rng.choice(list(INSERTION_SLOTS)))
    y = INSERT_Y if rng.uniform() < 0.5 else tuple(-v for v in reversed(INSERT_Y))
    x, y = rng.uniform(*INSERT_X), rng.uniform(*y)
    if kind == "column":  # lying on its side, its axis level, any way round
        target = ObjectSpec("target", kind, (x, y, TABLE_TOP + COLUMN_RADIUS + 0.002),
                            (90.0, 0.0, float(rng.uniform(0, 180))))
    else:
        target = ObjectSpec("target", kind, (x, y, TABLE_TOP + 0.02))
    slot = str(rng.choice(INSERTION_SLOTS[kind]))
    movements = (
        MovementSpec("reach_to_grasp", AUTO, "target", None, name="grasp"),
        MovementSpec("transport", AUTO, "target", slot=slot, duration_s=INSERT_CARRY_S,
                     name="insert"),
        MovementSpec("return_home", AUTO, name="home"),
    )
    return Scenario(f"sweep_{seed}_{index}", Settings(), (target,), (), movements)


FAMILIES = ("single", "bimanual")
#: Bimanual scenes: a transfer (a column across the table, hand to hand) one time in three,
#: else a pair of pick-and-place tasks run at once, one per arm.
TRANSFER_SHARE = 1.0 / 3.0
#: A column lying on one side goes into a socket on the other: the arm of its side picks it
#: up and the other takes it, both with a full grip (held by a pinch at one end it turns
#: in the fingertips: in the hand that takes it, its far end sagged onto a socket of the base
#: and slipped 5.4 mm in a carry; measured 2026-12-21, aros sweep --family bimanual --seed 1).
TRANSFER_SOCKETS = {"right": "red_column_slot", "left": "green_column_slot"}
TRANSFER_X, TRANSFER_Y = (-0.50, -0.42), (0.60, 0.68)  # the right side; mirrored for the left


def _mirrored(obj: ObjectSpec, name: str) -> ObjectSpec:
    """``obj`` mirrored to the other side of the table (y -> -y, yaw -> -yaw)."""
    euler = (obj.euler_deg[0], obj.euler_deg[1], -obj.euler_deg[2])
    return ObjectSpec(name, obj.kind, (obj.pos[0], -obj.pos[1], obj.pos[2]), euler, obj.size,
                      obj.mass)


def bimanual_scenario(seed: int, index: int) -> Scenario:
    """Scene ``index`` of the bimanual family: one time in three a transfer (a column lying
    on one side of the table, picked up by that side's arm, passed to the other hand and put
    into a socket on the other side), else a pick-and-place for each arm at once (a target
    on each half of the table, each put down on its own half; grasps, placements and the
    returns home paired with ``with``)."""
    rng = np.random.default_rng([seed, index, 2])
    if rng.uniform() < TRANSFER_SHARE:
        giver = names.SIDES[int(rng.integers(0, 2))]
        taker = names.SIDES[1 - names.SIDES.index(giver)]
        sign = 1.0 if giver == "right" else -1.0
        x, y = rng.uniform(*TRANSFER_X), sign * rng.uniform(*TRANSFER_Y)
        column = ObjectSpec("target", "column", (x, y, TABLE_TOP + COLUMN_RADIUS + 0.002),
                            (90.0, 0.0, float(rng.uniform(-20, 20))))
        movements = (
            MovementSpec("reach_to_grasp", giver, "target", "full", name="grasp"),
            MovementSpec("handover", giver, "target", "full", name="pass",
                         duration_s=INSERT_CARRY_S),
            MovementSpec("transport", taker, "target", slot=TRANSFER_SOCKETS[giver],
                         duration_s=INSERT_CARRY_S, name="insert"),
            MovementSpec("return_home", giver, name="home_giver", with_="insert"),
            MovementSpec("return_home", taker, name="home_taker"),
        )
        return Scenario(f"bimanual_{seed}_{index}", Settings(), (column,), (), movements)
    objects, places = [], []
    for side in names.SIDES:
        target = _target(rng)
        place_h = 0.5 * (target.size[2] if target.kind == "box" else
                         target.size[1] if target.kind == "cylinder" else 0.04)
        for _ in range(20):  # a free spot of that half, away from where the target starts
            place = (rng.uniform(*PLACE_X), rng.uniform(*PLACE_Y), TABLE_TOP + place_h + 0.004)
            if np.hypot(place[0] - target.pos[0], place[1] - target.pos[1]) > 0.10:
                break
        if side == "right":
            objects.append(ObjectSpec("target_right", target.kind, target.pos,
                                      target.euler_deg, target.size, target.mass))
            places.append(place)
        else:
            objects.append(_mirrored(target, "target_left"))
            places.append((place[0], -place[1], place[2]))
    (right, left), (pr, pl) = objects, places
    movements = (
        MovementSpec("reach_to_grasp", "right", right.name, "precision", name="grasp_right"),
        MovementSpec("reach_to_grasp", "left", left.name, "precision", name="grasp_left",
                     with_="grasp_right"),
        MovementSpec("transport", "right", right.name, pos=pr, euler_deg=(0.0, 0.0, 0.0),
                     name="place_right"),
        MovementSpec("transport", "left", left.name, pos=pl, euler_deg=(0.0, 0.0, 0.0),
                     name="place_left", with_="place_right"),
        MovementSpec("return_home", "right", name="home_right"),
        MovementSpec("return_home", "left", name="home_left", with_="home_right"),
    )
    return Scenario(f"bimanual_{seed}_{index}", Settings(), tuple(objects), (), movements)


def scene(family: str, seed: int, index: int) -> Scenario:
    """Scene ``index`` of ``family`` (see :data:`FAMILIES`) for ``seed``."""
    if family == "bimanual":
        return bimanual_scenario(seed, index)
    return random_scenario(seed, index)


def random_scenario(seed: int, index: int) -> Scenario:
    """Scene ``index`` of the sweep with ``seed``: a slot insertion every
    ``INSERTION_EVERY``-th scene from scene 0 (at least a third of any sweep; drawn from a
    stream of its own), else a pick-and-place or a hand-over (the scene of that index in
    sweeps before slot insertions were drawn)."""
    if index % INSERTION_EVERY == 0:
        return insertion_scenario(seed, index, np.random.default_rng([seed, index, 1]))
    return pick_and_place_scenario(seed, index)


def pick_and_place_scenario(seed: int, index: int) -> Scenario:
    """The pick-and-place (or hand-over) scene ``index`` of ``seed``: the scenes of sweeps
    before slot insertions were drawn, under the same numbers."""
    rng = np.random.default_rng([seed, index])
    handover = rng.uniform() < 0.25
    handover_at = None
    if handover:  # handed over at a random place: the partner brings it there from its side
        handover_at = np.array([rng.uniform(*HANDOVER_X), rng.uniform(*HANDOVER_Y),
                                rng.uniform(*HANDOVER_Z)])
        target = ObjectSpec("target", "wheel", tuple(map(float, handover_at + PARTNER_START)),
                            (90.0, 0.0, float(rng.uniform(-150, -110))), held_by_human=True)
    else:
        target = _target(rng)
    obstacles = []
    tpos = np.array(target.pos) if handover_at is None else handover_at
    for k in range(int(rng.integers(0, 3))):
        # Between the shoulder and the target, on the table, off the straight line a bit.
        s = rng.uniform(0.35, 0.65)
        p = SHOULDER + s * (tpos - SHOULDER)
        p[:2] += rng.normal(0.0, 0.05, 2)
        if np.linalg.norm(p[:2] - tpos[:2]) < 0.14 or p[0] > -0.40:
            continue
        h = rng.uniform(0.08, 0.22)
        if handover and (np.linalg.norm(p[:2] - tpos[:2]) < REQUEST_ROOM
                         and TABLE_TOP + h > tpos[2] - REQUEST_ROOM):
            continue  # it would stand in the open hand of the request gesture
        if rng.uniform() < 0.5:
            w = rng.uniform(0.04, 0.08)
            obstacles.append(ObstacleSpec(f"obstacle{k}", "box", (p[0], p[1], TABLE_TOP + h / 2),
                                          (w, w, h), (0, 0, float(rng.uniform(0, 90)))))
        else:
            d = rng.uniform(0.04, 0.07)
            obstacles.append(ObstacleSpec(f"obstacle{k}", "cylinder",
                                          (p[0], p[1], TABLE_TOP + h / 2), (d, h)))
    place_h = 0.5 * (target.size[2] if target.kind == "box" else
                     target.size[1] if target.kind == "cylinder" else 0.04)
    for _ in range(20):  # a free spot: away from the obstacles and from the start
        place = (rng.uniform(*PLACE_X), rng.uniform(*PLACE_Y), TABLE_TOP + place_h + 0.004)
        clear = all(np.hypot(place[0] - o.pos[0], place[1] - o.pos[1]) > 0.13 for o in obstacles)
        if clear and np.hypot(place[0] - tpos[0], place[1] - tpos[1]) > 0.08:
            break
    movements = (
        MovementSpec("reach_to_grasp", "right", "target", "precision", name="grasp"),
        MovementSpec("transport", "right", "target", pos=place, euler_deg=(0.0, 0.0, 0.0),
                     name="place"),
        MovementSpec("return_home", "right", name="home"),
    )
    if handover:
        # The paper's P2-P3: the wheel taken from the partner's hand goes onto the near
        # axle. (Laid flat on the table it cannot go: a top pinch of an upright wheel would
        # have to put the hand through the table.)
        movements = (MovementSpec("request", "right", pos=tuple(map(float, handover_at)),
                                  name="request"),
                     movements[0],
                     MovementSpec("transport", "right", "target", slot=HANDOVER_SLOT,
                                  duration_s=HANDOVER_CARRY_S, name="place"), movements[2])
    return Scenario(f"sweep_{seed}_{index}", Settings(), (target,), tuple(obstacles), movements)


def run_one(seed: int, index: int, scenario: Scenario | None = None,
            family: str = "single") -> dict:
    """Plan, execute and judge one scene (``scenario``, default scene ``index`` of
    ``seed`` in ``family``); never raises for a bad scene (it is reported)."""
    from aros_sim.execute import Executor

    t0 = time.perf_counter()
    scenario = scene(family, seed, index) if scenario is None else scenario
    out: dict = {"index": index, "seed": seed, "movements": [], "error": None}
    try:
        ex = Executor(scenario)
        result = ex.run()
    except ScenarioError as exc:  # e.g. a random object overlapping an obstacle
        out.update(success=False, reachable=False, error=str(exc), wall_s=0.0)
        return out
    measured = [m.to_dict() for m in result.movements]
    attach_human_likeness(measured, result.recording.arrays(),
                          {s: ArmIndex.build(ex.model, s).dof for s in names.SIDES}, names.SIDES)
    for m, hl in zip(result.movements, (d.get("human_likeness") for d in measured),
                     strict=True):  # none for a movement that never ran
        finals = [s for s in m.subproblems if s["name"].startswith("Pa")]
        out["movements"].append({
            "name": m.name, "type": m.type, "success": m.success,
            "plan_success": m.plan_success, "skipped": m.skipped,
            "final_postures_solved": all(s["success"] for s in finals),
            "verified_free": bool(m.plan_success and m.min_clearance_m is not None
                                  and m.min_clearance_m >= 0),
            "collisions": len(m.collisions), "grasp_success": m.grasp_success,
            "grasp_drift_m": m.grasp_drift_m, "grasp_drift_deg": m.grasp_drift_deg,
            "placement_error_m": m.placement_error_m, "plan_cpu_s": m.plan_cpu_s,
            "with": m.with_movement, "delay_s": m.delay_s,
            "pair_clearance_m": m.pair_clearance_m, "apart": m.apart,
            "normalized_jerk": hl and hl["normalized_jerk"],
            "velocity_peaks": hl and hl["movement_units"],
            "human_likeness": hl, "message": m.message,
        })
    out["insertion"] = any(mv.slot is not None and mv.object is not None
                           and not scenario.object(mv.object).held_by_human
                           for mv in scenario.movements if mv.type == "transport")
    out["transfer"] = any(mv.type == "handover" for mv in scenario.movements)
    out["pairs"] = sum(1 for mv in scenario.movements if mv.with_ is not None)
    out["success"] = result.success
    # Reachable: no movement's plan failed. The run stops at its first failed movement; if
    # that one was planned (and then failed in physics: a slip, a collision, a placement
    # off its seat) the scene was reachable and counts as a failure.
    first = next((mv for mv in out["movements"] if not mv["success"]), None)
    out["reachable"] = first is None or bool(first["plan_success"])
    out["wall_s"] = time.perf_counter() - t0
    return out


def _pct(values: list[bool]) -> float | None:
    return None if not values else 100.0 * sum(values) / len(values)


def human_likeness_distribution(entries: list[dict | None]) -> dict:
    """Median and 90th percentile of each measure over the movements' ``human_likeness``
    entries (those missing or None are left out, and counted in ``n``)."""
    out: dict = {"n": sum(1 for e in entries if e)}
    for key in MEASURES:
        values = [e[key] for e in entries if e and e.get(key) is not None]
        out[key] = {"median": float(np.median(values)) if values else None,
                    "p90": float(np.percentile(values, 90)) if values else None}
    return out


def summarise(runs: list[dict]) -> dict:
    moves = [m for r in runs for m in r["movements"]]
    types = sorted({m["type"] for m in moves})
    plan_ms = np.array([1000 * m["plan_cpu_s"] for m in moves if m["plan_cpu_s"] > 0])
    reachable = [r for r in runs if r.get("reachable")]
    insertions = [r for r in runs if r.get("insertion")]
    disagreements = sum(1 for m in moves if m["verified_free"] and m["collisions"] > 0)
    nj = [m["normalized_jerk"] for m in moves
          if m["success"] and m["normalized_jerk"] is not None
          and m["normalized_jerk"] == m["normalized_jerk"]]  # None, or NaN in older files
    peaks = [m["velocity_peaks"] for m in moves if m["success"]]
    return {
        "runs": len(runs),
        "success_rate_pct": _pct([bool(r.get("success")) for r in runs]),
        "reachable_runs": len(reachable),
        "reachable_success_rate_pct": _pct([bool(r["success"]) for r in reachable]),
        "insertion_scenes": len(insertions),
        "insertion_reachable": len([r for r in insertions if r.get("reachable")]),
        "insertion_success_rate_pct": _pct([bool(r["success"]) for r in insertions
                                            if r.get("reachable")]),
        "success_rate_by_type_pct": {t: _pct([m["success"] for m in moves if m["type"] == t])
                                     for t in types},
        "collision_rate_pct": _pct([m["collisions"] > 0 for m in moves]),
        "grasp_success_pct": _pct([bool(m["grasp_success"]) for m in moves
                                   if m["type"] == "reach_to_grasp" and m["plan_success"]]),
        "placement_success_pct": _pct([m["placement_error_m"] is not None and m["success"]
                                       for m in moves if m["type"] == "transport"
                                       and m["plan_success"]]),
        "planning_ms": {
            "median": float(np.median(plan_ms)) if plan_ms.size else None,
            "p90": float(np.percentile(plan_ms, 90)) if plan_ms.size else None,
            "max": float(plan_ms.max()) if plan_ms.size else None,
        },
        "normalized_jerk_median": float(np.median(nj)) if nj else None,
        "velocity_peaks_mean": float(np.mean(peaks)) if peaks else None,
        "human_likeness_by_type": {t: human_likeness_distribution(
            [m.get("human_likeness") for m in moves if m["type"] == t and m["success"]])
            for t in types},
        "verified_free_but_collided": disagreements,
        "transfer_scenes": len([r for r in runs if r.get("transfer")]),
        "transfer_success_rate_pct": _pct([bool(r["success"]) for r in runs
                                           if r.get("transfer") and r.get("reachable")]),
        "pairs": sum(1 for m in moves if m.get("with")),
        "pairs_at_once": sum(1 for m in moves if m.get("with") and m.get("delay_s") is not None),
        "pair_delays_s": [m["delay_s"] for m in moves if m.get("with")
                          and m.get("delay_s") is not None],
        "errors": sum(1 for r in runs if r.get("error")),
    }


def _ignore_sigint() -> None:
    """Pool initializer: Ctrl-C reaches the whole process group, but only the parent acts on it
    (it terminates the workers), so a worker never dies half-way with its own traceback.
    Workers started under :func:`_children_ignore_sigint` ignore it from the start; this
    covers a worker that the pool starts later in place of one that died."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _children_ignore_sigint() -> Iterator[None]:
    """Processes started in the block inherit an ignored SIGINT, so a worker that is still
    starting up does not die of Ctrl-C with a traceback of its own; a Ctrl-C that comes
    meanwhile is held (blocked, not lost) and delivered here at the end of the block."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _local(seed: int, n: int, workers: int, progress: Callable[[], None],
           family: str = "single") -> list[dict]:
    runs = []
    if workers <= 1:
        for i in range(n):
            runs.append(run_one(seed, i, family=family))
            progress()
        return runs
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    pool = None
    try:
        with _children_ignore_sigint():
            pool = ctx.Pool(min(workers, n), initializer=_ignore_sigint)
        for run in pool.imap_unordered(functools.partial(run_one, seed, family=family),
                                       range(n)):
            runs.append(run)
            progress()
        pool.close()
    except BaseException:  # Ctrl-C or a failed scene: stop the scenes still running now
        if pool is not None:
            pool.terminate()
        raise
    finally:
        if pool is not None:
            pool.join()
    return runs


def _ray(seed: int, n: int, address: str | None, progress: Callable[[], None],
         family: str = "single") -> tuple[list, int]:
    """The scenes as Ray tasks; the runs and the number of CPUs Ray had for them."""
    try:
        import ray
    except ImportError:
        raise ArosError("--ray needs Ray: pip install 'aros-sim[ray]'") from None
    started = not ray.is_initialized()
    if started:
        ray.init(address=address or None, include_dashboard=False, log_to_driver=False,
                 logging_level=logging.WARNING)
    try:
        cpus = int(ray.cluster_resources().get("CPU", 0))
        remote = ray.remote(run_one)
        pending = [remote.remote(seed, i, family=family) for i in range(n)]
        runs = []
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            runs.extend(ray.get(done))
            progress()
        return runs, cpus
    finally:
        if started:
            ray.shutdown()


def run_sweep(n: int, seed: int = 0, workers: int = 1, ray_address: str | None = None,
              use_ray: bool = False, progress: bool = False, family: str = "single") -> dict:
    """Run ``n`` scenes of ``family``; returns ``{"summary": ..., "runs": [...]}`` sorted by
    index."""
    if family not in FAMILIES:
        raise ScenarioError(f"--family must be one of {', '.join(FAMILIES)}, got {family!r}")
    if n < 1:
        raise ScenarioError(f"--n must be at least 1, got {n}")
    if workers < 1:
        raise ScenarioError(f"--workers must be at least 1, got {workers}")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, desc="sweep", unit="scene")

    def tick() -> None:
        if bar is not None:
            bar.update(1)

    t0 = time.perf_counter()
    try:
        if use_ray:
            runs, workers = _ray(seed, n, ray_address, tick, family)
        else:
            runs = _local(seed, n, workers, tick, family)
    finally:
        if bar is not None:
            bar.close()
    runs.sort(key=lambda r: r["index"])
    summary = summarise(runs)
    summary.update(seed=seed, family=family, workers=workers,
                   engine="ray" if use_ray else "processes",
                   wall_s=time.perf_counter() - t0)
    return {"summary": summary, "runs": runs}


def write_sweep(out_dir: Path, doc: dict) -> Path:
    """Write ``sweep.json`` and ``sweep.png`` into ``out_dir``; each is whole or not there.

    Both are written to hidden temporary files first and renamed at the end, so an error or
    Ctrl-C leaves the folder as it was (a folder this call created is removed again).
    """
    created = not out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    json_tmp = out_dir / f".sweep.json.partial-{os.getpid()}"
    png_tmp = out_dir / f".sweep.png.partial-{os.getpid()}.png"
    try:
        json_tmp.write_text(json.dumps(json_safe(doc), indent=2))
        _plot(png_tmp, doc)
        json_tmp.replace(out_dir / "sweep.json")
        png_tmp.replace(out_dir / "sweep.png")
    except BaseException:
        if created and not any(p for p in out_dir.iterdir() if p not in (json_tmp, png_tmp)):
            shutil.rmtree(out_dir, ignore_errors=True)
        raise
    finally:
        json_tmp.unlink(missing_ok=True)
        png_tmp.unlink(missing_ok=True)
    return out_dir


def _plot(path: Path, doc: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = doc["summary"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    rates = {k: v for k, v in s["success_rate_by_type_pct"].items() if v is not None}
    axes[0].bar(list(rates), list(rates.values()), color="tab:green")
    axes[0].set_ylim(0, 100)
    axes[0].set_ylabel("success [%]")
    axes[0].set_title(f"{s['runs']} scenes, seed {s['seed']}")
    ms = [1000 * m["plan_cpu_s"] for r in doc["runs"] for m in r["movements"]
          if m["plan_cpu_s"] > 0]
    if ms:
        axes[1].hist(ms, bins=30, color="tab:blue")
    axes[1].set_xlabel("planning time per movement [ms CPU]")
    axes[1].set_ylabel("movements")
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)

