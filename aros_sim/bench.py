"""Benchmarks behind ``aros bench``: the planner on the paper's P1-P4, the whole sequence,
the physics, rendering and the environment, measured side by side in one process.

P1: request gesture (Pb, final posture given); P2: reach-to-grasp the wheel handed over by
the human (Pa + Pb); P3: transport the wheel onto the wheel 1 axle (Pa1 + Pa2 + Pb);
P4: return home from the request gesture (Pb). Each problem is solved in the ``fast``
(ours: screened transcriptions, exact Hessian for Pa, warm starts) and ``paper`` (L-BFGS,
IPOPT defaults, cold start, full transcription) settings; times are CPU seconds of the
solves (process time), medians and p90 over repeats. The paper's published Tables 2 and 3
are set beside ours by :mod:`aros_sim.paper_tables`.
"""

from __future__ import annotations

import os
import statistics
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from aros_sim import model as aros_model
from aros_sim.paper_tables import comparison
from aros_sim.robot import arm_description
from planners import obstacles as ob
from planners.plan import MovementPlan
from planners.planner import ArmPlanner
from planners.settings import PlannerSettings, SolverSettings
from planners.targets import Grasp, HeldObject, PalmTarget, Placement, disc_spheres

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
    model = aros_model.load_scene()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    adr = model.joint("wheel1_free").qposadr[0]
    data.qpos[adr:adr + 3] = HANDOVER
    data.qpos[adr + 3:adr + 7] = [np.sqrt(0.5), 0, np.sqrt(0.5), 0]
    mujoco.mj_forward(model, data)
    planner = ArmPlanner(model, arm_description(model, "right"), settings)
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
    q = sc.planner.arm.model_q_numeric(x)[0]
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
    held = HeldObject.from_data(sc.model, held_state, "wheel1", sc.planner.description.palm_site,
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




def planner_table(repeats: int = 3, modes: tuple[str, ...] = ("fast", "paper")
                  ) -> dict[str, dict]:
    """Per subproblem (P1b, P2a, P2b, P3a1, P3a2, P3b, P4b): statistics of each setting in
    ``modes`` (both by default; ``("fast",)`` for ours alone), over ``repeats`` runs after
    one untimed run that builds the NLP structures (a subproblem's CPU counts the whole
    call, and a structure's first use builds it)."""
    rows: dict[str, dict[str, list]] = {}
    for mode in modes:
        sc = scenario(PlannerSettings(solver=SolverSettings(mode=mode)))
        run_all(sc)  # builds the structures
        for _ in range(repeats):
            for name, plan in run_all(sc).items():
                for k, s in enumerate(plan.stats):
                    key = f"{name}{s.name[1:]}" if len(plan.stats) > 1 or k else f"{name}b"
                    rows.setdefault(key, {}).setdefault(mode, []).append((s, plan.success))
    out = {}
    for key in sorted(rows):
        entry: dict = {}
        for mode, label in (("fast", "ours"), ("paper", "paper")):
            runs = rows[key].get(mode, [])
            if not runs:
                continue
            ms = [1e3 * s.cpu_s for s, _ in runs]
            s0 = runs[0][0]
            entry[f"{label}_ms"] = statistics.median(ms)
            entry[f"{label}_p90_ms"] = float(np.percentile(ms, 90))
            entry[f"{label}_stats"] = {
                "N": s0.N, "N_T": s0.N_T, "M_eq": s0.M_eq, "M_ineq": s0.M_ineq,
                "n_eq": s0.n_eq, "n_ineq": s0.n_ineq, "obj": s0.obj,
                "iterations": s0.iterations, "status": s0.status,
                "success": all(ok for _, ok in runs)}
        if "ours_ms" in entry and "paper_ms" in entry:
            entry["ratio"] = entry["paper_ms"] / entry["ours_ms"]
        out[key] = entry
    return out


#: Issue 3's targets for the planner, issue 4's for the sequence, issue 15's for the loops
#: against bare ``mj_step`` (speed ratio, time ratio) and the environment [steps/s].
TARGETS = {"pa_median_ms": 5.0, "pb_median_ms": 25.0, "min_ratio": 10.0, "aim_ratio": 20.0,
           "sequence_s": 2.0, "realtime_factor": 20.0, "physics_loop_vs_bare": 0.85,
           "sequence_vs_bare": 1.3, "env_steps_per_s": 3000.0}


def planner_summary(table: dict[str, dict]) -> dict:
    """What the targets are stated in, from :func:`planner_table`: the median of our Pa
    times (P2a, P3a1, P3a2) and of our Pb times (P1b, P2b, P3b, P4b) [ms], and the
    smallest ratio to the paper setting with its problem."""
    pa = [e["ours_ms"] for k, e in table.items() if k[2:3] == "a" and "ours_ms" in e]
    pb = [e["ours_ms"] for k, e in table.items() if k[2:3] == "b" and "ours_ms" in e]
    ratios = {k: e["ratio"] for k, e in table.items() if "ratio" in e}
    worst = min(ratios, key=ratios.get) if ratios else None
    return {"pa_median_ms": statistics.median(pa) if pa else None,
            "pb_median_ms": statistics.median(pb) if pb else None,
            "min_ratio": ratios[worst] if worst else None, "min_ratio_problem": worst}


HANDOVER_SEQUENCE = "toy_vehicle_handover"  # the embedded sequence, the partner's nut


def sequence(scenario_obj=None, workers: int | None = None) -> dict:
    """Plan + simulate the embedded sequence without rendering, as ``aros demo`` does (its
    grasp choices in ``workers`` processes, default :func:`aros_sim.parallel.default_workers`):
    wall time, realtime factor (simulated time / the time spent in ``mj_step``, each call
    timed where it runs: the bare physics of the run's own states) and ``vs_bare``, the
    whole time over that bare time."""
    from aros_sim.execute import Executor
    from aros_sim.parallel import default_workers
    from aros_sim.scenario import default_scenario

    workers = workers or default_workers()
    t0 = time.perf_counter()
    ex = Executor(scenario_obj or default_scenario(), workers=workers)
    result = ex.run()
    wall = time.perf_counter() - t0
    return {"sequence_s": wall, "plan_cpu_s": result.plan_cpu_s, "plan_workers": workers,
            "plan_wall_s": wall - result.exec_wall_s,
            "sim_time_s": result.sim_time_s, "sim_wall_s": result.sim_wall_s,
            "realtime_factor": result.sim_time_s / max(result.sim_wall_s, 1e-9),
            "vs_bare": wall / max(result.sim_wall_s, 1e-9),
            "loop_wall_s": result.loop_wall_s,
            "loop_vs_bare": result.sim_wall_s / max(result.loop_wall_s, 1e-9),
            "success": result.success,
            "movements_ok": sum(m.success for m in result.movements),
            "movements": len(result.movements)}


def swing_reference(q0: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """The physics benchmark's reference for both arms (right j1..j7, left j1..j7) from
    their home posture ``q0``: a swing up and away and back once per 2 s, sampled at the
    times ``t`` (n,): q [rad], qd [rad/s], qdd [rad/s^2], each (n, 14)."""
    swing = np.radians([30, 0, 0, -40, 30, 30, -20, -30, 0, 0, -40, -30, 30, 20])
    w, t = 2 * np.pi * 0.5, np.asarray(t, dtype=float)[:, None]
    return (q0 + 0.5 * (1 - np.cos(w * t)) * swing, 0.5 * w * np.sin(w * t) * swing,
            0.5 * w * w * np.cos(w * t) * swing)


def bare_rollout_s(model: mujoco.MjModel, state: np.ndarray, controls: np.ndarray) -> float:
    """CPU seconds of bare ``mj_step`` from ``state`` (``mjSTATE_FULLPHYSICS``) under the
    per-step ``controls`` (n, nu), in one ``mujoco.rollout`` call (no Python between steps):
    the reference the loops are compared with."""
    from mujoco import rollout

    data = mujoco.MjData(model)
    t0 = time.process_time()
    rollout.rollout(model, data, state, controls[None])
    return time.process_time() - t0


def full_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """``data``'s ``mjSTATE_FULLPHYSICS`` state vector (what a rollout starts from)."""
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    out = np.zeros(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, out, kind)
    return out


def physics_loop(seconds: float = 4.0, rounds: int = 3) -> dict[str, float]:
    """The executor's physics loop against bare ``mj_step`` on the same states.

    The scene at home, both arms swinging up and away and back (clear of everything, the
    objects at rest) under the executor's control: the arms' PD servos inside MuJoCo
    (:func:`aros_sim.control.arm_servos`), their targets for the whole swing computed
    first (:class:`aros_sim.control.ServoTargets`, timed with the loop), then one step a
    control row with the contact monitor and the recording reading every step, as
    :meth:`aros_sim.execute.Executor._run_steps` does. The controls it applied are
    replayed open loop from the same start by one ``mujoco.rollout`` call: the bare
    physics of the same states. CPU time of this process, the best of ``rounds``
    interleaved rounds (the least disturbed by other processes). ``vs_bare`` is loop
    speed / bare speed.
    """
    from aros_sim import names
    from aros_sim.control import PDGains, ServoTargets, arm_servos
    from aros_sim.execute import Recording
    from aros_sim.verdicts import ContactMonitor

    spec = aros_model.load_scene_spec()
    gains = PDGains(damping_ff=True)
    arm_servos(spec, [j for s in names.SIDES for j in names.arm_joints(s)], gains)
    model = spec.compile()
    data = mujoco.MjData(model)
    arms = [aros_model.ArmIndex.build(model, s) for s in names.SIDES]
    servo = ServoTargets(model, arms, gains)
    act = np.concatenate([a.arm_act for a in arms])
    steps = int(seconds / model.opt.timestep)
    aros_model.reset_home(model, data)
    q_ref, qd_ref, qdd_ref = swing_reference(np.concatenate([data.qpos[a.qpos] for a in arms]),
                                             np.arange(1, steps + 1) * model.opt.timestep)
    loop, bare = [], []
    for _ in range(rounds):
        aros_model.reset_home(model, data)
        start = full_state(model, data)
        monitor, recording = ContactMonitor(model), Recording(capacity=steps)
        t0 = time.process_time()
        controls = np.tile(data.ctrl, (steps, 1))
        controls[:, act] = servo.targets(data, q_ref, qd_ref, qdd_ref)
        ctrl = data.ctrl
        for row in controls:
            ctrl[:] = row
            mujoco.mj_step(model, data)
            monitor.check(data)
            recording.add(data, 0.0)
        loop.append(time.process_time() - t0)
        bare.append(bare_rollout_s(model, start, controls))
    # The executor's tracking error: each step's reference against the state it starts from.
    qadr = np.concatenate([a.qpos for a in arms])
    before = np.vstack([start[1:1 + model.nq][qadr], recording.qpos[:-1, qadr]])
    err = np.abs(q_ref - before).max()
    return {"sim_s": seconds, "loop_cpu_s": min(loop), "bare_cpu_s": min(bare),
            "realtime_factor": seconds / min(loop), "bare_realtime_factor": seconds / min(bare),
            "vs_bare": min(bare) / min(loop), "max_tracking_error_deg": float(np.degrees(err))}


def physics_realtime_factor(seconds: float = 4.0) -> float:
    """Simulated seconds per CPU second of :func:`physics_loop` (control included)."""
    return physics_loop(seconds)["realtime_factor"]


def render_fps(frames: int = 60, size: tuple[int, int] = (640, 480)) -> dict[str, float]:
    """Frames/s of the ``fast`` and ``stills`` presets at ``size``, interleaved."""
    from aros_sim.render import SceneRenderer, ensure_gl_backend

    ensure_gl_backend()
    model = aros_model.load_scene()
    q0 = model.key_qpos[0].copy()
    hinges = [int(model.jnt_qposadr[j]) for j in range(model.njnt)
              if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    poses = np.tile(q0, (frames, 1))
    poses[:, hinges] += 0.2 * np.sin(np.linspace(0, 2 * np.pi, frames)[:, None]
                                     + np.arange(len(hinges)))
    out = {}
    for preset, n in (("fast", frames), ("stills", max(5, frames // 10))):
        with SceneRenderer(model, "front", size, preset) as r:
            r.render_qpos(poses[0])  # warm up
            t0 = time.perf_counter()
            for q in poses[:n]:
                r.render_qpos(q)
            out[preset] = n / (time.perf_counter() - t0)
    return out


def env_speed(steps: int = 2000, rounds: int = 3) -> dict[str, float]:
    """ARoS/ReachGrasp-v0 (``gymnasium.make``, 50 Hz control, random actions, resetting at
    episode ends) against bare ``mj_step`` of its scene on the same states.

    Each episode's start state and the controls the environment set are replayed open loop
    by ``mujoco.rollout`` (each control held for the ``frame_skip`` physics steps it held
    for). CPU time of this process, the best of ``rounds`` rounds. ``steps_per_s``:
    environment steps/s; ``bare_steps_per_s``: bare physics steps/s of the scene;
    ``vs_bare``: the environment's physics steps/s over the bare ones.
    """
    import gymnasium

    from aros_sim.envs import register_envs

    register_envs()
    env = gymnasium.make("ARoS/ReachGrasp-v0")
    raw = env.unwrapped
    model, data, skip = raw.model, raw.data, raw.frame_skip
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    best_env, best_bare = np.inf, np.inf
    for _ in range(rounds):
        env.reset(seed=0)
        episodes = [(full_state(model, data), [])]
        t0 = time.process_time()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            episodes[-1][1].append(data.ctrl.copy())
            if term or trunc:
                env.reset()
                episodes.append((full_state(model, data), []))
        best_env = min(best_env, time.process_time() - t0)
        best_bare = min(best_bare, sum(
            bare_rollout_s(model, start, np.repeat(np.array(ctrl), skip, axis=0))
            for start, ctrl in episodes if ctrl))
    env.close()
    return {"steps_per_s": steps / best_env, "bare_steps_per_s": steps * skip / best_bare,
            "frame_skip": skip, "vs_bare": best_bare / best_env}


def env_steps_per_s(steps: int = 2000) -> float:
    """ARoS/ReachGrasp-v0 steps per CPU second (see :func:`env_speed`)."""
    return env_speed(steps, rounds=1)["steps_per_s"]


def run_bench(repeats: int = 3, with_sequence: bool = True, render: bool = True,
              progress=None) -> dict:
    """Everything ``aros bench`` measures, as the JSON document it writes."""
    def step(name: str) -> None:
        if progress:
            progress(name)

    doc: dict = {"machine": {"cpus": os.cpu_count(), "load_average": os.getloadavg()[0]}}
    step("planner P1-P4, both settings")
    doc["planner"] = planner_table(repeats)
    doc["planner_summary"] = planner_summary(doc["planner"])
    doc["paper_comparison"] = comparison(doc["planner"])
    doc["targets"] = dict(TARGETS)
    step("physics")
    doc["physics"] = loop = physics_loop()
    doc["physics_realtime_factor"] = loop["realtime_factor"]
    doc["physics_loop_vs_bare"] = loop["vs_bare"]
    if with_sequence:
        step("whole sequence (plan + simulate)")
        seq = sequence()
        doc["sequence_s"] = seq["sequence_s"]
        doc["realtime_factor"] = seq["realtime_factor"]
        doc["sequence_vs_bare"] = seq["vs_bare"]
        doc["sequence"] = seq
        # ... and with the nut handed over (no regrasp to plan): the sequence as it was
        # before the demo took the nut from the table, comparable with earlier runs
        step("whole sequence, the nut handed over")
        from aros_sim.scenario import embedded_scenario

        doc["sequence_handover"] = hand = sequence(embedded_scenario(HANDOVER_SEQUENCE))
        doc["sequence_handover_vs_bare"] = hand["vs_bare"]
    else:
        doc["sequence_s"] = None
        doc["sequence_vs_bare"] = None
        doc["sequence_handover"] = doc["sequence_handover_vs_bare"] = None
        doc["realtime_factor"] = doc["physics_realtime_factor"]
    step("rendering")
    doc["render_fps"] = render_fps() if render else None
    step("environment")
    doc["env"] = env = env_speed()
    doc["env_steps_per_s"] = env["steps_per_s"]
    doc["env_bare_steps_per_s"] = env["bare_steps_per_s"]
    return doc
