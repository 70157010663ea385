"""Plan and run a human-like reach with an obstacle on any MuJoCo arm.

    python scripts/any_arm.py MODEL.xml --joints J1 ... J7 --palm-site SITE
        [--gripper SLIDE [SLIDE]] [--target X Y Z] [--approach X Y Z]
        [--obstacle X Y Z HX HY HZ] [--keyframe NAME] [--duration S]
        [--out DIR] [--no-render] [--camera NAME] [--size WxH]

The arm starts in ``--keyframe`` (default: the model's first keyframe, else ``qpos0``). The
palm site's origin goes to ``--target`` with its z axis along ``--approach`` (defaults: the
start palm moved 0.25 m along +y and 0.15 m down, approach unchanged); a box obstacle
(``--obstacle``: centre and half sizes [m]; default: a 0.08 m cube half way between the
start and the target, 0.05 m below the straight line) stands in the way. The planner
(:meth:`planners.ArmPlanner.reach`: Pa + Pb, verified with MuJoCo distances) plans the
movement; the arm's own actuators (torque motors or position servos) run it in physics.

Writes into ``--out`` (default ``out/any_arm``): ``result.json`` (success, the plan's
subproblem statistics, its verification, tracking errors, contacts), ``trajectory.npz``
(``time``, ``qpos``, ``qvel``, ``ctrl``, ``tracking_error``, ``palm`` as ``aros run``) and
``scene.xml``, and ``video.mp4`` unless ``--no-render``. Exit code 0: planned, verified and
run without contacts; 1: not; 2: bad input (one line naming the field).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import shutil
import sys
import time
from pathlib import Path

if __name__ == "__main__" and "--no-render" not in sys.argv[1:]:
    from aros_sim.render import ensure_gl_backend

    ensure_gl_backend()  # before anything imports mujoco

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from aros_sim.arm_run import ArmRun  # noqa: E402
from aros_sim.errors import ArosError  # noqa: E402
from aros_sim.outputs import json_safe, save_npz  # noqa: E402
from planners import (  # noqa: E402
    ArmDescription,
    ArmPlanner,
    PalmTarget,
    ParallelJawGripper,
    PlannerError,
    PlannerSettings,
)
from planners.obstacles import from_names  # noqa: E402

LOG = logging.getLogger("any_arm")
OBSTACLE = "any_arm_obstacle"
CAMERA = "any_arm_view"


class InputError(Exception):
    """Bad command-line input: one line, exit code 2."""


def parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", type=Path, help="MJCF file of the arm (or a scene with it)")
    p.add_argument("--joints", nargs="+", required=True, help="arm joints, base to wrist")
    p.add_argument("--palm-site", required=True, help="site at the palm (z: approach)")
    p.add_argument("--gripper", nargs="+", default=(), metavar="SLIDE",
                   help="one or two slide joints of a parallel-jaw gripper")
    p.add_argument("--target", nargs=3, type=float, metavar=("X", "Y", "Z"))
    p.add_argument("--approach", nargs=3, type=float, metavar=("X", "Y", "Z"))
    p.add_argument("--obstacle", nargs=6, type=float,
                   metavar=("X", "Y", "Z", "HX", "HY", "HZ"))
    p.add_argument("--keyframe", help="start keyframe (default: the first one)")
    p.add_argument("--duration", type=float, default=2.0, help="movement time T [s]")
    p.add_argument("--out", type=Path, default=Path("out/any_arm"))
    p.add_argument("--no-render", action="store_true")
    p.add_argument("--camera", default=CAMERA)
    p.add_argument("--size", default="640x480", help="video size WxH")
    return p.parse_args(argv)


def load_spec(args: argparse.Namespace) -> mujoco.MjSpec:
    """The arm's model with an obstacle box (placed by :func:`place_obstacle`), a camera
    aimed at the arm and a light."""
    if not args.model.is_file():
        raise InputError(f"model: {args.model} is not a file")
    try:
        spec = mujoco.MjSpec.from_file(str(args.model))
        model = spec.compile()
    except Exception as e:  # noqa: BLE001  (MuJoCo's parse errors are plain exceptions)
        raise InputError(f"model: {args.model} does not load: {e}") from None
    missing = [j for j in args.joints + list(args.gripper)
               if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) < 0]
    if missing:
        joints = [model.joint(j).name for j in range(model.njnt)]
        raise InputError(f"--joints: {missing[0]!r} does not exist; allowed: "
                         f"{', '.join(joints)}")
    body = spec.worldbody.add_body(name=OBSTACLE)
    body.add_geom(name=OBSTACLE, type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.04] * 3,
                  rgba=[0.8, 0.3, 0.3, 1])
    spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1], diffuse=[0.8, 0.8, 0.8])
    if not any(int(t) == int(mujoco.mjtGeom.mjGEOM_PLANE) for t in model.geom_type):
        spec.worldbody.add_geom(name="any_arm_floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
                                size=[2, 2, 0.1], rgba=[0.5, 0.5, 0.52, 1], contype=0,
                                conaffinity=0)  # drawn, never touched
    cam = spec.worldbody.add_camera(name=CAMERA, pos=[1.7, -1.5, 1.5])
    cam.mode = mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODY
    root = int(model.body_rootid[model.jnt_bodyid[model.joint(args.joints[0]).id]])
    cam.targetbody = model.body(root).name
    spec.visual.global_.offwidth = max(spec.visual.global_.offwidth, 1920)
    spec.visual.global_.offheight = max(spec.visual.global_.offheight, 1080)
    return spec


def place_obstacle(spec: mujoco.MjSpec, centre: np.ndarray, half: np.ndarray
                   ) -> mujoco.MjModel:
    """The model with the obstacle box at ``centre`` with half sizes ``half`` [m]."""
    spec.body(OBSTACLE).pos = centre
    spec.geom(OBSTACLE).size = half
    return spec.compile()


def start_state(model: mujoco.MjModel, keyframe: str | None) -> mujoco.MjData:
    data = mujoco.MjData(model)
    if keyframe is not None:
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, keyframe)
        if key < 0:
            names = [model.key(k).name for k in range(model.nkey)]
            raise InputError(f"--keyframe: {keyframe!r} does not exist; allowed: "
                             f"{', '.join(names) or '(none)'}")
        mujoco.mj_resetDataKeyframe(model, data, key)
    elif model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    return data


def task(args: argparse.Namespace, data: mujoco.MjData, palm: int
         ) -> tuple[PalmTarget, np.ndarray, np.ndarray]:
    """The palm target and the obstacle's centre and half sizes (see the module docstring)."""
    start = data.site_xpos[palm].copy()
    approach = (np.array(args.approach) if args.approach
                else data.site_xmat[palm].reshape(3, 3)[:, 2].copy())
    goal = np.array(args.target) if args.target else start + [0.0, 0.25, -0.15]
    try:
        target = PalmTarget(goal, approach)
    except PlannerError as e:
        raise InputError(f"--target/--approach: {e}") from None
    if args.obstacle:
        centre, half = np.array(args.obstacle[:3]), np.array(args.obstacle[3:])
        if np.any(half <= 0):
            raise InputError("--obstacle: half sizes HX HY HZ must be > 0")
    else:
        centre, half = 0.5 * (start + goal) - [0.0, 0.0, 0.05], np.full(3, 0.04)
    return target, centre, half


def describe(model: mujoco.MjModel, args: argparse.Namespace) -> ArmDescription:
    hand = ParallelJawGripper.from_model(model, args.gripper) if args.gripper else None
    return ArmDescription.from_joints(model, args.joints, args.palm_site, hand,
                                      name=args.model.stem)


def run(args: argparse.Namespace) -> int:
    spec = load_spec(args)
    try:
        size = tuple(int(v) for v in args.size.lower().split("x"))
        assert len(size) == 2 and min(size) > 0
    except (ValueError, AssertionError):
        raise InputError(f"--size: {args.size!r} is not WxH (e.g. 640x480)") from None
    if not args.duration > 0:
        raise InputError(f"--duration: {args.duration} must be > 0 s")
    model = spec.compile()
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, args.palm_site) < 0:
        sites = [model.site(k).name for k in range(model.nsite)]
        raise InputError(f"--palm-site: {args.palm_site!r} does not exist; allowed: "
                         f"{', '.join(n for n in sites if n) or '(none)'}")
    target, centre, half = task(args, start_state(model, args.keyframe),
                                model.site(args.palm_site).id)
    model = place_obstacle(spec, centre, half)
    data = start_state(model, args.keyframe)
    desc = describe(model, args)
    planner = ArmPlanner(model, desc, PlannerSettings(T=args.duration), qpos=data.qpos)
    others = [model.geom(g).name for g in range(model.ngeom)
              if model.geom(g).name and int(model.geom_bodyid[g]) not in
              ArmRun(model, data, desc).arm_bodies and model.geom_type[g] !=
              mujoco.mjtGeom.mjGEOM_PLANE]
    obstacles = from_names(model, data, others)
    q0 = planner.variables_from_qpos(data.qpos)
    t0 = time.process_time()
    plan = planner.reach(q0, target, obstacles, data)
    plan_cpu = time.process_time() - t0
    LOG.info("plan: %s (%.0f ms CPU) %s", "ok" if plan.success else "FAILED", 1e3 * plan_cpu,
             plan.message)
    arm_run = ArmRun(model, data, desc)
    wall = time.perf_counter()
    worst = arm_run.run(plan.phases, settle_s=0.5) if plan.success else 0.0
    wall = time.perf_counter() - wall
    rec = arm_run.record
    palm_error = float(np.linalg.norm(data.site(args.palm_site).xpos - target.position))
    ok = plan.success and not rec.contacts
    v = plan.verification
    doc = {
        "model": str(args.model), "success": ok, "plan_success": plan.success,
        "message": plan.message, "joints": list(desc.arm_joints),
        "hand": type(desc.hand).__name__, "target": target.position.tolist(),
        "approach": target.approach.tolist(),
        "obstacle": {"centre": centre.tolist(), "half_sizes": half.tolist()},
        "plan_cpu_s": plan_cpu,
        "subproblems": [dataclasses.asdict(s) for s in plan.stats],
        "min_clearance_m": None if v is None else v.min_clearance,
        "max_tracking_error_deg": float(np.degrees(worst)),
        "final_palm_error_m": palm_error if plan.success else None,
        "collisions": [c.to_dict() for c in rec.contacts],
        "sim_time_s": float(data.time), "sim_wall_s": wall,
        "actuation": arm_run.control.mode,
    }
    write(args, spec, model, doc, rec.arrays() if rec.time else {}, size)
    print(f"{'SUCCESS' if ok else 'FAILED'}: plan {1e3 * plan_cpu:.0f} ms CPU, "
          f"tracking max {np.degrees(worst):.3f} deg, {len(rec.contacts)} contacts; "
          f"wrote {args.out}/")
    return 0 if ok else 1


def write(args: argparse.Namespace, spec: mujoco.MjSpec, model: mujoco.MjModel, doc: dict,
          rec: dict, size: tuple[int, int]) -> None:
    """Everything into a temporary folder first, then renamed: nothing half-written."""
    out = args.out
    tmp = out.parent / f".{out.name}.partial-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        (tmp / "result.json").write_text(json.dumps(json_safe(doc), indent=2, default=str))
        if rec:
            save_npz(tmp / "trajectory.npz", rec)
        (tmp / "scene.xml").write_text(spec.to_xml())
        if rec and not args.no_render:
            from aros_sim.video import render_video

            render_video(model, rec["time"], rec["qpos"], tmp / "video.mp4",
                         segments=[(rec["time"][0], rec["time"][-1], "reach")],
                         camera=args.camera, size=size, progress=False)
        shutil.rmtree(out, ignore_errors=True)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    args = parse(argv)
    try:
        return run(args)
    except (InputError, PlannerError, ArosError) as e:
        print(f"any_arm: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
