"""The planner as an expert for ``ARoS/ReachGrasp-v0``: human-like demonstrations as actions.

For the episode in progress, :class:`PlannerExpert` asks the project's planner
(:class:`planners.planner.ArmPlanner`, built once per environment on the environment's own
model) for

1. a reach-to-grasp from the arm's current posture (Pa + Pb, nj = 9: the hand opens on the
   way), with ARoS's grasp frames for the object (:func:`aros_sim.planning.grasp_frames`);
2. the finger closing to the planner's contact angle plus the scenario squeeze (as the
   executor does);
3. a transport of the grasped object to ``lift_m`` straight above where it lies (Pa1 + Pa2 +
   Pb, nj = 7, then the direct insertion movement, here upwards): the lift;

then samples the joint references at the environment's control rate and turns them into the
environment's normalised target increments. The plan is open loop, computed once from the
state at the call. Obstacles are the environment's: table top, base, its obstacles, the torso
and head (the welded left arm is far from the right arm's workspace and left out).
"""

from __future__ import annotations

import logging
import math
import weakref
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from aros_sim import names
from aros_sim.errors import EnvError
from aros_sim.scenario import Settings
from planners.trajectory import minjerk

if TYPE_CHECKING:
    from aros_sim.envs.reach_grasp import ActionLayout, ReachGraspEnv
    from planners import ArmPlanner, MovementPlan, Obstacle

log = logging.getLogger(__name__)

UP = np.array([0.0, 0.0, 1.0])
#: Height of the lift's approach pose above the object's resting pose [m].
LIFT_APPROACH_CLEARANCE = 0.02


@dataclass
class ExpertDemo:
    """A planned demonstration for one episode.

    Attributes:
        actions: (n, actions) normalised actions, float32 (empty if ``usable`` is False).
        references: (n, actions) joint references the actions track [rad].
        labels: (n,) the stage of each step: ``reach``, ``close``, ``lift`` or ``hold``.
        usable: every subproblem converged (and, unless accepted without, the plans passed the
            planner's MuJoCo verification).
        verified: both plans passed the planner's verification.
        plan_cpu_s: CPU time of the planner's subproblems [s].
        saturated: steps whose action had to be clipped to [-1, 1] (the reference moved
            faster than ``max_arm_speed`` / ``max_hand_speed``).
        message: why a plan failed or was not verified.
        subproblems: the planner's statistics per subproblem, as dicts.
    """

    actions: np.ndarray
    references: np.ndarray
    labels: np.ndarray
    usable: bool
    verified: bool = False
    plan_cpu_s: float = 0.0
    saturated: int = 0
    message: str = ""
    subproblems: list[dict] = field(default_factory=list)


#: Planners per env and settings, dropped with their env.
_PLANNERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def planner_for(env: ReachGraspEnv, settings: Settings) -> ArmPlanner:
    """The planner of the env's working arm for these settings, built once per env (its NLP
    structures are cached inside it, so only the first plan pays for building them)."""
    from aros_sim.robot import arm_description
    from planners import ArmPlanner, PlannerSettings, SolverSettings

    cache = _PLANNERS.setdefault(env, {})
    if settings not in cache:
        mode = "paper" if settings.solver == "paper" else "fast"
        planner_settings = PlannerSettings(
            T=settings.duration_s, tb=settings.tb, n_t=settings.n_t,
            solver=SolverSettings(mode=mode),
        )  # fmt: skip
        desc = arm_description(env.model, env.layout.side)
        cache[settings] = ArmPlanner(env.model, desc, planner_settings)
    return cache[settings]


def episode_obstacles(env: ReachGraspEnv) -> list[Obstacle]:
    """The env's obstacles for the planner: every colliding geom that is neither the working
    arm, the target nor the welded other arm, at its pose now."""
    from planners import from_geom

    m, d = env.model, env.data
    mujoco.mj_kinematics(m, d)
    other = next(s for s in names.SIDES if s != env.layout.side)
    skip = set(env.robot_geoms().tolist()) | set(env.object_geoms().tolist())
    out = []
    for g in range(m.ngeom):
        if not (m.geom_contype[g] or m.geom_conaffinity[g]):
            continue
        if g in skip:
            continue
        if m.body(m.geom_bodyid[g]).name.startswith(f"{other}_"):
            continue
        out.append(from_geom(m, d, g))
    return out


class PlannerExpert:
    """Plans a demonstration for the current episode of a :class:`ReachGraspEnv`.

    Args:
        env: the (unwrapped) environment, just reset.
        settings: movement duration, tb, N_T, solver mode and squeeze (the scenario settings).
        grip: ``precision`` or ``full``.
        lift_m: height of the lift above the object's resting pose [m]. The transport's
            approach pose is put 2 cm above the resting pose (its approach distance is
            ``lift_m - 0.02``), so that its direct insertion movement is the lift.
        hold_s: hold at the end, beyond the environment's success hold time [s].
        close_s: finger closing time [s].
        accept_unverified: use plans whose subproblems converged but that the planner's
            MuJoCo verification flagged (e.g. the open hand grazing the target on arrival).
    """

    def __init__(
        self,
        env: ReachGraspEnv,
        settings: Settings | None = None,
        grip: str = "precision",
        lift_m: float = 0.10,
        hold_s: float = 0.3,
        close_s: float = 0.5,
        accept_unverified: bool = False,
    ) -> None:
        self.env = env
        self.settings = settings or Settings()
        self.grip = grip
        self.lift_m = lift_m
        self.hold_s = hold_s
        self.close_s = close_s
        self.accept_unverified = accept_unverified

    def plan(self) -> ExpertDemo:
        from aros_sim.planning import grasp_frames, palm_axes
        from planners import Grasp, HeldObject, Placement

        env = self.env
        m, dt, lay = env.model, env.dt, env.layout
        planner = planner_for(env, self.settings)
        obstacles = episode_obstacles(env)
        d = env.data
        obj = env.object_body
        pos, rot = d.xpos[obj].copy(), d.xmat[obj].reshape(3, 3).copy()
        kind = env.object_shape.kind
        size = _full_size(env)
        grasps = []
        for frame in grasp_frames(kind, pos, rot, size):
            _, x_axis = palm_axes(frame)
            grasps.append(Grasp(frame.centre, frame.approach, frame.radius, self.grip, x_axis))
        target = _target_obstacle(env)

        q0 = planner.variables_from_qpos(d.qpos)
        q0[lay.n_arm:] = _hand_variables(env.joint_targets, lay)  # the servo commands
        reach = planner.reach_to_grasp(
            q0, grasps, target, obstacles, d, target_body=m.body(obj).name
        )
        stats = [_stat(s) for s in reach.stats]
        cpu = reach.cpu_s
        ok, verified, message = self._judge(reach)
        if not ok:
            return self._failed(message, cpu, stats, lay.n)
        refs, labels = [], []
        self._sample(reach.phases, dt, lay, refs, labels, "reach")

        # Close the fingers on the object (contact angle + squeeze), the arm still.
        closed = refs[-1].copy()
        closed[lay.fingers] = reach.grip_angle + math.radians(self.settings.squeeze_deg)
        start = refs[-1].copy()
        n_close = max(1, round(self.close_s / dt))
        for k in range(n_close):
            refs.append(start + (closed - start) * minjerk((k + 1) / n_close))
            labels.append("close")

        # Lift: transport the held object (as it will sit in the hand at the planned grasp
        # posture) to lift_m above its pose, inserting upwards.
        scratch = mujoco.MjData(m)
        scratch.qpos[:] = d.qpos
        scratch.qpos[env.arm.qpos] = closed[lay.arm]
        mujoco.mj_kinematics(m, scratch)
        spread, finger = _hand_variables(closed, lay)
        spheres = np.array([[0.0, 0.0, 0.0, _bounding_radius(env)]])  # in the object frame
        held = HeldObject.from_data(
            m, scratch, m.body(obj).name, planner.description.palm_site, spheres, finger, spread
        )
        placement = Placement(pos + self.lift_m * UP, rot, UP, symmetric=kind != "box")
        q_grasp = np.concatenate([closed[lay.arm], [spread, finger]])
        approach = self.lift_m - LIFT_APPROACH_CLEARANCE
        lift = planner.transport(
            q_grasp, placement, held, obstacles, scratch, approach_distance=approach
        )
        stats += [_stat(s) for s in lift.stats]
        cpu += lift.cpu_s
        ok, lift_verified, lift_message = self._judge(lift)
        if not ok:
            return self._failed(lift_message, cpu, stats, lay.n)
        verified = verified and lift_verified
        message = "; ".join(msg for msg in (message, lift_message) if msg)
        self._sample(lift.phases, dt, lay, refs, labels, "lift", hand=closed[lay.hand])
        n_hold = math.ceil((env.hold_time + self.hold_s) / dt)
        refs += [refs[-1].copy() for _ in range(n_hold)]
        labels += ["hold"] * n_hold

        references = np.array(refs)
        actions, saturated = self.to_actions(references)
        return ExpertDemo(
            actions, references, np.array(labels), True, verified, cpu, saturated, message, stats
        )

    def to_actions(self, references: np.ndarray) -> tuple[np.ndarray, int]:
        """Normalised actions that move the env's targets onto ``references`` (one per step),
        and how many of them had to be clipped."""
        env = self.env
        target = env.joint_targets
        step = env.layout.step
        lower, upper = env.layout.lower, env.layout.upper
        actions = np.empty_like(references)
        saturated = 0
        for k, ref in enumerate(references):
            a = (np.clip(ref, lower, upper) - target) / step
            if np.abs(a).max() > 1.0 + 1e-9:
                saturated += 1
            a = np.clip(a, -1.0, 1.0)
            actions[k] = a
            target = np.clip(target + a * step, lower, upper)
        return actions.astype(np.float32), saturated

    def _judge(self, plan: MovementPlan) -> tuple[bool, bool, str]:
        """(usable, verified, message) of a plan."""
        converged = bool(plan.stats) and all(s.success for s in plan.stats) and plan.phases
        verified = bool(plan.success)
        if verified:
            return True, True, ""
        message = plan.message or f"{plan.kind} failed"
        if converged and self.accept_unverified:
            log.info("expert: using an unverified %s plan (%s)", plan.kind, message)
            return True, False, message
        return False, False, message

    @staticmethod
    def _sample(phases, dt: float, lay: ActionLayout, refs: list, labels: list,  # noqa: ANN001
                label: str, hand: np.ndarray | None = None) -> None:
        for phase in phases:
            n = max(1, round(phase.T / dt))
            s = phase.sample((np.arange(n) + 1) * dt)
            cols = {j: k for k, j in enumerate(phase.joints)}
            arm = s.q[:, [cols[j] for j in lay.arm_joints]]
            if hand is None:
                hand_q = s.q[:, [cols[j] for j in lay.hand_joints]]
            else:
                hand_q = np.broadcast_to(hand, (n, len(hand)))
            refs.extend(np.hstack([arm, hand_q]))
            labels.extend([label] * n)

    @staticmethod
    def _failed(message: str, cpu: float, stats: list[dict], n_actions: int) -> ExpertDemo:
        log.warning("expert: %s", message)
        empty = np.zeros((0, n_actions))
        return ExpertDemo(
            empty.astype(np.float32), empty, np.array([], dtype=str), False, False, cpu, 0,
            message, stats,
        )  # fmt: skip


def _hand_variables(targets: np.ndarray, lay: ActionLayout) -> tuple[float, float]:
    """The planner's hand variables (spread, finger) of the env's hand targets: the planner's
    hand model has equal fingers, so finger is their mean [rad]."""
    return float(targets[lay.spread]), float(np.mean(targets[lay.fingers]))


def _stat(s) -> dict:  # noqa: ANN001 - planners.nlp.SubproblemStats
    keys = ("name", "N", "N_T", "M_eq", "M_ineq", "n_eq", "n_ineq", "obj", "cpu_s",
            "iterations", "status", "success")  # fmt: skip
    return {k: getattr(s, k) for k in keys if hasattr(s, k)}


def _full_size(env: ReachGraspEnv) -> tuple[float, ...] | None:
    """The object's full extents as scenario files give them (primitives only) [m]."""
    shape = env.object_shape
    if shape.kind not in ("box", "cylinder", "sphere"):
        return None
    p = shape.parts[0]
    return {
        "box": tuple(2.0 * s for s in p.size),
        "cylinder": (2.0 * p.size[0], 2.0 * p.size[1]),
        "sphere": (2.0 * p.size[0],),
    }[shape.kind]


def _bounding_radius(env: ReachGraspEnv) -> float:
    """Radius of a sphere about the object's origin that contains it [m]."""
    r = 0.0
    for p in env.object_shape.parts:
        if p.type == "box":
            extent = float(np.linalg.norm(p.size))
        elif p.type == "cylinder":
            extent = math.hypot(p.size[0], p.size[1])
        else:
            extent = p.size[0]
        r = max(r, float(np.linalg.norm(p.pos)) + extent)
    return r


def _target_obstacle(env: ReachGraspEnv) -> Obstacle:
    """The target as one primitive (its single geom, or a cylinder bounding a ring)."""
    from aros_sim.planning import object_obstacle
    from planners import from_geom

    m, d = env.model, env.data
    geoms = env.object_geoms()
    if len(geoms) == 1:
        return from_geom(m, d, int(geoms[0]))
    return object_obstacle(m, d, env.object_body, env.object_shape.kind)


def check_demo(demo: ExpertDemo) -> None:
    """Raise :class:`EnvError` if a demonstration could not be planned."""
    if not demo.usable:
        raise EnvError(f"the planner found no demonstration: {demo.message}")
