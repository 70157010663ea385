"""Benchmark of the human-like planner on the paper's problems P1-P4 in the ARoS scene.

P1: request gesture (Pb, final posture given); P2: reach-to-grasp the wheel handed over by
the human (Pa + Pb); P3: transport the wheel onto the wheel 1 axle (Pa1 + Pa2 + Pb);
P4: return home from the request gesture (Pb). Prints the paper's Tables 2 and 3 for the
``fast`` (exact Hessian, warm starts) and ``paper`` (L-BFGS, IPOPT defaults, cold start)
settings side by side.

Usage: ``python scripts/bench_planner.py [--repeats N]``. The scenario functions are also
used by the planner's tests.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from planners import obstacles as ob  # noqa: E402
from planners.description import ArmDescription  # noqa: E402
from planners.plan import MovementPlan  # noqa: E402
from planners.planner import ArmPlanner  # noqa: E402
from planners.settings import PlannerSettings, SolverSettings  # noqa: E402
from planners.targets import (  # noqa: E402
    Grasp,
    HeldObject,
    PalmTarget,
    Placement,
    disc_spheres,
)

SCENE = REPO / "assets" / "scene.xml"
HANDOVER = np.array([-0.45, 0.25, 1.25])  # wheel centre at the hand-over (clear of the plate) [m]
REQUEST_PALM = np.array([-0.40, 0.35, 1.10])  # palm at the request gesture [m]
REQUEST_APPROACH = np.array([-0.7, 0.0, 0.7])  # palm z: forward and up
OPEN = 0.35  # finger variable of the open hand [rad]
APPROACH = 0.15  # approach pose behind the slot: the wheel clears the axle's end [m]
OBJECTS = {"wheel1": (0.07, 0.02), "wheel2": (0.07, 0.02), "nut1": (0.05, 0.02),
           "nut2": (0.05, 0.02), "blue_column": (0.045, 0.17), "red_column": (0.045, 0.17),
           "green_column": (0.045, 0.17), "magenta_column": (0.045, 0.17)}
STATIC = ("table_top", "base_pedestal", "base_plate", "wheel1_axle", "torso", "pedestal", "head")


@dataclass
class Scenario:
    model: mujoco.MjModel
    data: mujoco.MjData
    planner: ArmPlanner
    q_home: np.ndarray


def cylinder(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> ob.Obstacle:
    """The bounding cylinder of a task object (radius, half length from OBJECTS)."""
    b = model.body(body).id
    r, h = OBJECTS[body]
    return ob.Obstacle(body, "cylinder", data.xpos[b].copy(), data.xmat[b].reshape(3, 3).copy(),
                       np.array([r, r, h]), tuple(ob.colliding_geoms(model, b)))


def obstacles(sc: Scenario, without: tuple[str, ...] = ()) -> list[ob.Obstacle]:
    """Table, base, torso, pedestal, head and the objects near the right arm."""
    mujoco.mj_kinematics(sc.model, sc.data)
    objs = [cylinder(sc.model, sc.data, n) for n in ("nut1", "blue_column") if n not in without]
    return ob.from_names(sc.model, sc.data, STATIC) + objs


def scenario(settings: PlannerSettings | None = None) -> Scenario:
    """The scene at home, wheel 1 held by the human at the hand-over pose (axis along x)."""
    model = mujoco.MjModel.from_xml_path(str(SCENE))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    adr = model.joint("wheel1_free").qposadr[0]
    data.qpos[adr:adr + 3] = HANDOVER
    data.qpos[adr + 3:adr + 7] = [np.sqrt(0.5), 0, np.sqrt(0.5), 0]
    mujoco.mj_forward(model, data)
    planner = ArmPlanner(model, ArmDescription.from_prefix(model, "right_"), settings)
    return Scenario(model, data, planner, planner.variables_from_qpos(data.qpos))


def wheel_grasps(sc: Scenario) -> list[Grasp]:
    """Top pinch of the standing wheel across its faces, near the top of the rim."""
    w = cylinder(sc.model, sc.data, "wheel1")
    up, axis = np.array([0.0, 0, 1]), w.rotation[:, 2]
    return [Grasp(w.position + 0.045 * up, -up, 0.02, "precision", s * np.cross(axis, -up))
            for s in (1.0, -1.0)]


def end_state(sc: Scenario, plan: MovementPlan, finger: float | None = None) -> mujoco.MjData:
    """A copy of the scene with the arm at the end of ``plan`` (fingers at ``finger``)."""
    d = mujoco.MjData(sc.model)
    d.qpos[:] = sc.data.qpos
    ph = plan.phases[-1]
    x = ph.thetaf.copy()
    if finger is not None:
        x[-1] = finger
    q = np.concatenate([x[:7], ph.hand_a @ x[7:] + ph.hand_b])
    d.qpos[[sc.model.joint(j).qposadr[0] for j in ph.joints]] = q
    mujoco.mj_forward(sc.model, d)
    return d


def run_all(sc: Scenario) -> dict[str, MovementPlan]:
    """P1-P4: P1 and P2 start at home, P3 at P2's grasp, P4 at P1's end."""
    p, q0 = sc.planner, sc.q_home
    r1 = p.final_posture(q0, PalmTarget(REQUEST_PALM, REQUEST_APPROACH), obstacles(sc),
                         hand=[0.0, OPEN])
    plans = {"P1": p.request(q0, np.concatenate([r1.x, [0.0, OPEN]]), obstacles(sc),
                             sc.data)}
    plans["P2"] = p2 = p.reach_to_grasp(q0, wheel_grasps(sc), cylinder(sc.model, sc.data,
                                                                       "wheel1"),
                                        obstacles(sc), sc.data, target_body="wheel1")
    if not p2.success:
        return plans
    held_state = end_state(sc, p2, p2.grip_angle)
    held = HeldObject.from_data(sc.model, held_state, "wheel1", "right_palm",
                                disc_spheres(0.07, 0.04), p2.grip_angle)
    q_grasp = p2.phases[-1].thetaf.copy()
    q_grasp[-1] = p2.grip_angle
    place = Placement.from_site(sc.model, held_state, "wheel1_slot")
    plans["P3"] = p.transport(q_grasp, place, held, obstacles(sc), held_state,
                              approach_distance=APPROACH)
    # P4: back home from the request gesture (the paper's P4b is a direct movement too);
    # from the insertion pose the way home needs a retraction first (see the report).
    plans["P4"] = p.return_home(plans["P1"].phases[-1].thetaf, q0, obstacles(sc), sc.data)
    return plans


def _fmt(v: float) -> str:
    return f"{v:.4g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.3e}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="solves per setting (median)")
    args = ap.parse_args()
    rows: dict[str, dict[str, list]] = {}
    for mode in ("fast", "paper"):
        sc = scenario(PlannerSettings(solver=SolverSettings(mode=mode)))
        for rep in range(args.repeats):
            for name, plan in run_all(sc).items():
                for k, s in enumerate(plan.stats):
                    key = f"{name}{s.name[1:]}" if len(plan.stats) > 1 or k else f"{name}b"
                    rows.setdefault(key, {}).setdefault(mode, []).append((s, plan.success))
            del rep
    fields = ("N", "N_T", "M_eq", "M_ineq", "n_eq", "n_ineq")
    print(f"{'problem':8s} " + " ".join(f"{f:>6s}" for f in fields)
          + f" {'Obj fast':>10s} {'Obj paper':>10s} {'ms fast':>9s} {'ms paper':>9s}"
          + f" {'ratio':>6s} {'it f/p':>8s}  status fast / paper")
    for key in sorted(rows):
        fast, paper = rows[key].get("fast", []), rows[key].get("paper", [])
        s = (fast or paper)[0][0]
        med = {m: statistics.median(x[0].cpu_s for x in v) * 1e3 if v else float("nan")
               for m, v in (("fast", fast), ("paper", paper))}
        ratio = med["paper"] / med["fast"] if fast and paper else float("nan")
        it = f"{fast[0][0].iterations if fast else '-'}/{paper[0][0].iterations if paper else '-'}"
        cols = []
        for f in fields:  # "fast/paper" where the two settings solved different sizes
            vals = {getattr(x[0], f) for x in fast[:1] + paper[:1]}
            cols.append(f"{getattr(s, f):6d}" if len(vals) == 1 else
                        f"{getattr(fast[0][0], f)}/{getattr(paper[0][0], f)}".rjust(6))
        print(f"{key:8s} " + " ".join(cols)
              + f" {_fmt(fast[0][0].obj) if fast else '-':>10s}"
              + f" {_fmt(paper[0][0].obj) if paper else '-':>10s}"
              + f" {med['fast']:9.1f} {med['paper']:9.1f} {ratio:6.2f} {it:>8s}"
              + f"  {fast[0][0].status if fast else '-'} / {paper[0][0].status if paper else '-'}")
    print("CPU ms: median over repeats of the subproblem's process time (all IK-seed retries "
          "included); plans verified with mj_geomDistance; a/b = fast/paper where the dense "
          "check made one setting re-solve Pb with N_T = 20.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
