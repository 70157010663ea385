"""The planner as an expert for ``ARoS/ReachGrasp-v0``: human-like demonstrations as actions.

For the episode in progress, :class:`PlannerExpert` builds the same situation as a scenario
world (the object at its pose, the obstacles as static boxes; :mod:`aros_sim.world`) and asks
the project's planner (:class:`aros_sim.planning.MotionPlanner`, through the executor that
owns it) for

1. a reach-to-grasp from the arm's current posture (Pa + Pb, the hand opening on the way),
2. the finger closing to the planner's contact angle plus the scenario's squeeze,
3. a transport of the grasped object to ``lift_m`` above where it lies (the lift),

then samples the joint references at the environment's control rate and turns them into the
environment's normalised target increments. The plan is open loop: it is computed once from
the state at the call, and the actions reproduce it as long as the physics follows the plan.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from aros_sim.errors import EnvError
from aros_sim.scenario import MovementSpec, ObjectSpec, ObstacleSpec, Scenario, Settings

if TYPE_CHECKING:
    from aros_sim.envs.reach_grasp import ReachGraspEnv

log = logging.getLogger(__name__)

TARGET = "target"


@dataclass
class ExpertDemo:
    """A planned demonstration for one episode.

    Attributes:
        actions: (n, 11) normalised actions, float32.
        references: (n, 11) joint references the actions track [rad].
        labels: (n,) the stage of each step: ``reach``, ``close``, ``lift`` or ``hold``.
        success: whether every planning problem converged.
        plan_cpu_s: CPU time of the planner [s].
        saturated: steps where an action had to be clipped to [-1, 1] (the reference moved
            faster than ``max_arm_speed`` / ``max_hand_speed``).
        message: why planning failed, if it did.
        subproblems: the planner's statistics per subproblem.
    """

    actions: np.ndarray
    references: np.ndarray
    labels: np.ndarray
    success: bool
    plan_cpu_s: float = 0.0
    saturated: int = 0
    message: str = ""
    subproblems: list[dict] = field(default_factory=list)


class PlannerExpert:
    """Plans a demonstration for the current episode of a :class:`ReachGraspEnv`.

    Args:
        env: the (unwrapped) environment, just reset.
        settings: planner and execution settings (movement duration, squeeze...).
        grip: ``precision`` or ``full``.
        lift_m: height of the lift above the object's resting pose [m].
        hold_s: hold at the end, beyond the environment's success hold time [s].
        close_s: finger closing time [s].
    """

    def __init__(
        self,
        env: ReachGraspEnv,
        settings: Settings | None = None,
        grip: str = "precision",
        lift_m: float = 0.10,
        hold_s: float = 0.3,
        close_s: float = 0.5,
    ) -> None:
        self.env = env
        self.settings = settings or Settings()
        self.grip = grip
        self.lift_m = lift_m
        self.hold_s = hold_s
        self.close_s = close_s

    def scenario(self) -> Scenario:
        """The episode as a scenario: the object where it lies, obstacles where they stand."""
        env = self.env
        pos, quat = env.object_pose()
        yaw = math.degrees(2.0 * math.atan2(quat[3], quat[0]))
        shape = env.object_shape
        size = None
        if shape.kind in ("box", "cylinder", "sphere"):
            p = shape.parts[0]
            size = {
                "box": tuple(2.0 * s for s in p.size),
                "cylinder": (2.0 * p.size[0], 2.0 * p.size[1]),
                "sphere": (2.0 * p.size[0],),
            }[shape.kind]
        obj = ObjectSpec(
            TARGET, shape.kind, tuple(pos), (0.0, 0.0, yaw), size, shape.mass if size else None
        )
        obstacles = tuple(
            ObstacleSpec(
                f"obstacle{k}",
                "box",
                tuple(env.data.mocap_pos[m]),
                tuple(env.scene_config.obstacle_size),
            )
            for k, m in enumerate(env._obstacle_mocap)
        )
        movement = MovementSpec(type="reach_to_grasp", object=TARGET, grip=self.grip)
        return Scenario("reach_grasp_expert", self.settings, (obj,), obstacles, (movement,))

    def plan(self) -> ExpertDemo:
        from aros_sim.execute import Executor

        env = self.env
        dt = env.dt
        ex = Executor(self.scenario())
        side = "right"
        arm = ex.arms[side]
        d = ex.data
        d.qpos[arm.qpos] = env.data.qpos[env.arm.qpos]
        d.qvel[arm.dof] = env.data.qvel[env.arm.dof]
        obj = ex.model.body(TARGET).id
        kind = env.object_shape.kind
        ex.model_forward()

        q0, v0, a0 = ex.measured_state(side)
        hand0 = (float(env.joint_targets[7]), float(np.mean(env.joint_targets[8:])))
        reach = ex.planner.reach_to_grasp(
            side, d, q0, v0, a0, hand0, obj, kind, self.grip, ex.obstacle_bodies({obj})
        )
        cpu = reach.cpu_s
        subproblems = list(reach.subproblems)
        if not reach.success:
            return self._failed(reach.message or "reach-to-grasp planning failed", cpu, subproblems)
        refs, labels = [], []
        self._sample(reach.phases, dt, refs, labels, "reach")

        # Close the fingers on the object, the arm holding its final posture.
        squeeze = math.radians(self.settings.squeeze_deg)
        closed = refs[-1].copy()
        closed[8:] = reach.grip_angle + squeeze
        n_close = max(1, round(self.close_s / dt))
        start = refs[-1].copy()
        for k in range(n_close):
            s = _minjerk((k + 1) / n_close)
            refs.append(start + (closed - start) * s)
            labels.append("close")

        # Lift: the planner's transport of the held object to lift_m above its pose.
        q_grasp = closed[:7]
        d.qpos[arm.qpos] = q_grasp
        d.qvel[arm.dof] = 0.0
        ex.model_forward()
        pos, rot = ex.body_pose(obj)
        seat_pos = pos + np.array([0.0, 0.0, self.lift_m])
        hand_closed = (float(closed[7]), float(np.mean(closed[8:])))
        lift = ex.planner.transport(
            side,
            d,
            q_grasp,
            np.zeros(7),
            np.zeros(7),
            hand_closed,
            obj,
            kind,
            seat_pos,
            rot,
            reach.grip_angle,
            ex.obstacle_bodies({obj}),
        )
        cpu += lift.cpu_s
        subproblems += list(lift.subproblems)
        if not lift.success:
            return self._failed(lift.message or "lift planning failed", cpu, subproblems)
        self._sample(lift.phases, dt, refs, labels, "lift", hand=closed[7:])
        n_hold = math.ceil((env.hold_time + self.hold_s) / dt)
        refs += [refs[-1].copy() for _ in range(n_hold)]
        labels += ["hold"] * n_hold

        references = np.array(refs)
        actions, saturated = self.to_actions(references)
        return ExpertDemo(
            actions, references, np.array(labels), True, cpu, saturated, "", subproblems
        )

    def to_actions(self, references: np.ndarray) -> tuple[np.ndarray, int]:
        """Normalised actions that move the env's targets onto ``references`` (one per step),
        and how many of them had to be clipped."""
        env = self.env
        target = env.joint_targets
        step = env.step_size
        lower, upper = env._lower, env._upper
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

    @staticmethod
    def _sample(phases, dt: float, refs: list, labels: list, label: str, hand=None) -> None:  # noqa: ANN001
        for phase in phases:
            n = max(1, round(phase.T / dt))
            s = phase.sample((np.arange(n) + 1) * dt)
            hand_cmd = s.hand if hand is None else np.broadcast_to(hand, (n, 4))
            for k in range(n):
                refs.append(np.concatenate([s.q[k], hand_cmd[k]]))
                labels.append(label)

    @staticmethod
    def _failed(message: str, cpu: float, subproblems: list[dict]) -> ExpertDemo:
        log.warning("expert: %s", message)
        empty = np.zeros((0, 11))
        return ExpertDemo(
            empty.astype(np.float32),
            empty,
            np.array([], dtype=str),
            False,
            cpu,
            0,
            message,
            subproblems,
        )


def _minjerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def check_demo(demo: ExpertDemo) -> None:
    """Raise :class:`EnvError` if a demonstration could not be planned."""
    if not demo.success:
        raise EnvError(f"the planner found no demonstration: {demo.message}")
