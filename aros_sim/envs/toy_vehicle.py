"""``ARoS/ToyVehicle-v0``: the toy-vehicle construction as a task-level decision problem.

Each step chooses one task primitive (request the wheel, grasp or transport an object, return
home); the lead's :class:`aros_sim.execute.Executor` plans it with the IPOPT planner and
executes it in physics, from the state the previous primitives left. The agent has to learn
the order of the assembly; the movements themselves are the planner's.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from typing import Any

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces

from aros_sim import model as aros_model
from aros_sim import names
from aros_sim.envs.display import EnvDisplay, warn_no_render_mode
from aros_sim.envs.reach_grasp import has_display
from aros_sim.errors import EnvError
from aros_sim.scenario import AUTO, MovementSpec, Scenario, embedded_scenario, load_scenario
from aros_sim.verdicts import axis_angle_between

log = logging.getLogger(__name__)

#: Where an object can be; observed as a one-hot per object, in this order.
STATUSES = ("on_table", "in_hand", "held_by_human", "inserted")
RENDER_MODES = ["rgb_array", "human"] if has_display() else ["rgb_array"]


@dataclass(frozen=True)
class TaskPrimitive:
    """One action of the task: a name and the movement it runs.

    Attributes:
        name: ``request``, ``grasp_<object>``, ``transport_<object>`` or ``return_home``.
        movement: the movement handed to the executor (its name is made unique per step).
    """

    name: str
    movement: MovementSpec


# The environment's scenario unless one is given: the toy vehicle with the nut handed over by
# the partner (the demo's toy_vehicle takes it from the table and stands it up first, a
# regrasp whose spot search costs tens of seconds of planning in every step that grasps it).
DEFAULT_SCENARIO = "toy_vehicle_handover"


def task_primitives(scenario: Scenario) -> tuple[TaskPrimitive, ...]:
    """The primitives of a scenario: request, then grasp and transport of every object that the
    scenario inserts somewhere (in the scenario's order), then return home, once per arm.

    Last, one ``request_<object>`` for every request of the scenario that names its object
    (the partner fetches it and hands it over). The arm, grip, squeeze and duration of a
    grasp, and the arm, slot and duration of a transport, are the scenario's own (a grasp
    without a movement in the scenario uses the transport's arm and a precision grip). The
    request and the first ``return_home`` use the arm of the scenario's first movement; every
    other arm that works gets its own ``return_home_<arm>``.
    """
    if not scenario.movements:
        raise EnvError(f"scenario '{scenario.name}' has no movements to take primitives from")
    arm = scenario.movements[0].arm
    grasps = {m.object: m for m in scenario.movements if m.type == "reach_to_grasp"}
    out = [TaskPrimitive("request", MovementSpec(type="request", arm=arm, name="request"))]
    arms = [arm]
    for mv in scenario.movements:
        if mv.type != "transport" or mv.object is None:
            continue
        own = grasps.get(mv.object)
        grasp = MovementSpec(
            type="reach_to_grasp",
            arm=mv.arm,
            object=mv.object,
            grip=own.grip if own else "precision",
            name=f"grasp_{mv.object}",
            duration_s=own.duration_s if own else None,
            squeeze_deg=own.squeeze_deg if own else None,
        )
        out.append(TaskPrimitive(grasp.name, grasp))
        transport = replace(mv, name=f"transport_{mv.object}", panels=())
        out.append(TaskPrimitive(transport.name, transport))
        for side in names.SIDES if mv.arm == AUTO else (mv.arm,):  # auto: either may work
            if side not in arms:
                arms.append(side)
    if len(out) == 1:
        raise EnvError(f"scenario '{scenario.name}' has no transport movement: nothing to insert")
    for side in arms:
        name = "return_home" if side == arm else f"return_home_{side}"
        out.append(TaskPrimitive(name, MovementSpec(type="return_home", arm=side, name=name)))
    for mv in scenario.movements:  # pieces the partner fetches and hands over
        if mv.type == "request" and mv.object is not None:
            name = f"request_{mv.object}"
            out.append(TaskPrimitive(name, replace(mv, name=name, panels=())))
    return tuple(out)


class ToyVehicleEnv(gymnasium.Env[np.ndarray, np.int64]):
    """Assemble the toy vehicle by choosing one planned, physically executed movement per step.

    ## Action space

    ``Discrete(1 + 2 k + a + r)`` for the ``k`` objects the scenario inserts, the ``a`` arms
    that work and the ``r`` objects it requests by name (default scenario, the embedded
    ``toy_vehicle_handover``: ``k = 3``, wheel1,
    nut1, blue_column, ``a = 2``, ``r = 1``, nut1; 10 actions).
    ``env.unwrapped.primitive_names`` lists them:

    | action | primitive |
    |---|---|
    | 0 | ``request``: the request gesture to the human partner |
    | 1 + 2 i | ``grasp_<object i>``: reach to grasp (from the table or the human's hand) |
    | 2 + 2 i | ``transport_<object i>``: transport and insert it at its slot |
    | 1 + 2 k | ``return_home``: the first arm back to the park posture |
    | 2 + 2 k .. | ``return_home_<arm>``: another arm back to the park posture |
    | 1 + 2 k + a .. | ``request_<object>``: the partner fetches the object and hands it over |

    A primitive that cannot run in the current state (transporting what the hand does not
    hold, grasping with a full hand) is a failed step; nothing moves. Anything that is not an
    integer in the space raises :class:`aros_sim.errors.EnvError`.

    ## Observation space

    ``Box(low, high, (4 k + 9 a,), float32)``:

    | index | observation | unit |
    |---|---|---|
    | 4 i .. 4 i + 3 | one-hot status of object i: on_table, in_hand, held_by_human, inserted | - |
    | 4 k + 9 j .. + 6 | arm j's joint angles j1..j7 (clipped to the range +- 0.1) | rad |
    | 4 k + 9 j + 7 | arm j's hand spread command | rad |
    | 4 k + 9 j + 8 | arm j's hand finger command (mean of the three) | rad |

    Arms in the order of ``env.unwrapped.sides`` (the request's arm first).

    "inserted" is measured, not remembered: the object is within the executor's placement
    tolerance (1 cm, 10 deg) of its slot and not in the hand. "on_table" means anywhere else.

    ## Rewards

    ``insertion_reward`` (1) for each object newly inserted by a step, minus
    ``failure_penalty`` when the step's movement fails (planning, grasp, placement or a
    collision), minus ``collision_penalty`` per colliding geom pair. Each term is in ``info``,
    with the primitive's name, the objects' statuses and the executor's verdict on the movement
    (``info["movement"]``: success, grasp, placement, collisions, message; its wall-clock
    timings are in ``env.unwrapped.last_result``).

    ## Episode end

    Terminated when every object is inserted; truncated by the registration's ``TimeLimit``
    (40 steps). One step is one movement of about ``duration_s`` (2 s) of simulated time plus
    settling, and takes seconds of wall time (IPOPT plans, then 500 Hz physics).

    ## Reset

    The scenario is rebuilt from scratch. ``object_jitter`` [m] moves the objects lying on the
    table by up to that much in x and y, drawn from the seeded generator (0: the scenario as
    written, and the seed changes nothing).
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 1}

    def __init__(
        self,
        scenario: Scenario | str | None = None,
        insertion_reward: float = 1.0,
        failure_penalty: float = 0.5,
        collision_penalty: float = 0.25,
        object_jitter: float = 0.0,
        render_mode: str | None = None,
        camera: str = "front",
        width: int = 640,
        height: int = 480,
    ) -> None:
        if render_mode == "human" and not has_display():
            raise EnvError(
                "render_mode='human' needs a display (DISPLAY or WAYLAND_DISPLAY is unset); "
                "use render_mode='rgb_array'"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise EnvError(
                f"render_mode '{render_mode}' is not supported; allowed: None, "
                f"{', '.join(self.metadata['render_modes'])}"
            )
        if not (math.isfinite(object_jitter) and object_jitter >= 0.0):
            raise EnvError(f"object_jitter must be >= 0 [m], got {object_jitter}")
        if scenario is None:
            scenario = embedded_scenario(DEFAULT_SCENARIO)
        elif isinstance(scenario, str):
            scenario = load_scenario(scenario)
        self.scenario = scenario
        self.primitives = task_primitives(scenario)
        self.primitive_names = tuple(p.name for p in self.primitives)
        self.objects = tuple(
            p.movement.object for p in self.primitives if p.movement.type == "transport"
        )
        self.sides = tuple(dict.fromkeys(p.movement.arm for p in self.primitives
                                         if p.movement.arm != AUTO))
        self.insertion_reward = insertion_reward
        self.failure_penalty = failure_penalty
        self.collision_penalty = collision_penalty
        self.object_jitter = float(object_jitter)
        self.render_mode = render_mode
        self.camera = camera
        self.width, self.height = int(width), int(height)
        #: Simulated seconds of one step, nominally (one movement); render_fps = 1 / 1 s.
        self.dt = 1.0 / self.metadata["render_fps"]

        self.action_space = spaces.Discrete(len(self.primitives))
        robot = aros_model.load_robot()
        self._blocks = self._arm_blocks(robot)
        self._obs_low, self._obs_high = self._observation_bounds(robot)
        self.observation_space = spaces.Box(
            self._obs_low.astype(np.float32), self._obs_high.astype(np.float32)
        )
        self.executor = None
        #: The executor's full result of the last step (with timings, which ``info`` omits).
        self.last_result = None
        self._display = (EnvDisplay(render_mode, self.camera, (self.width, self.height))
                         if render_mode else None)
        self._step_count = 0
        if render_mode == "rgb_array":
            from aros_sim.render import ensure_gl_backend

            ensure_gl_backend()

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        from aros_sim.execute import Executor  # the planner stack loads only when used

        super().reset(seed=seed)
        if options:
            raise EnvError(f"ToyVehicle takes no reset options, got {sorted(options)}")
        scenario = self._jittered_scenario()
        self.close_renderer()
        self.executor = Executor(scenario)
        ex = self.executor
        self._object_bodies = [ex.model.body(o).id for o in self.objects]
        self._seats = [
            ex._seat_pose(p.movement, ex.model.body(p.movement.object).id)
            for p in self.primitives
            if p.movement.type == "transport"
        ]
        self._step_count = 0
        obs, status = self._observe()
        self._inserted = np.array([s == "inserted" for s in status])
        if self.render_mode == "human":
            self.render()
        return obs, {"status": dict(zip(self.objects, status, strict=True))}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.executor is None:
            raise EnvError("call reset() before step()")
        index = self._check_action(action)
        primitive = self.primitives[index]
        self._step_count += 1
        movement = replace(primitive.movement, name=f"{self._step_count}:{primitive.name}")
        if movement.type == "reach_to_grasp":  # chosen with the object's transport in view
            transport = next(p.movement for p in self.primitives if p.movement.type ==
                             "transport" and p.movement.object == movement.object)
            self.executor.expect(movement, transport)
        result = self.executor.run_movement(movement)
        self.last_result = result
        obs, status = self._observe()
        inserted = np.array([s == "inserted" for s in status])
        newly = int(np.sum(inserted & ~self._inserted))
        self._inserted = inserted
        terms = {
            "reward_insertion": self.insertion_reward * newly,
            "reward_failure": 0.0 if result.success else -self.failure_penalty,
            "reward_collision": -self.collision_penalty * len(result.collisions),
        }
        reward = float(sum(terms.values()))
        terminated = bool(inserted.all())
        info = {
            **terms,
            "primitive": primitive.name,
            "status": dict(zip(self.objects, status, strict=True)),
            "movement": _deterministic(result.to_dict()),
            "is_success": terminated,
        }
        log.info(
            "step %d %s: success=%s reward=%.2f",
            self._step_count,
            primitive.name,
            result.success,
            reward,
        )
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            warn_no_render_mode()
            return None
        if self.executor is None:
            raise EnvError("call reset() before render()")
        ex = self.executor
        return self._display.show(ex.model, ex.data)

    def close_renderer(self) -> None:
        """Free the renderer and viewer (they belong to one reset's model)."""
        if self._display is not None:
            self._display.close()

    def close(self) -> None:
        self.close_renderer()

    # ------------------------------------------------------------------ helpers

    def _check_action(self, action: Any) -> int:
        a = np.asarray(action)
        if a.shape != () or not np.issubdtype(a.dtype, np.integer):
            raise EnvError(
                f"action must be one integer in [0, {self.action_space.n}), got {action!r}"
            )
        index = int(a)
        if not 0 <= index < self.action_space.n:
            raise EnvError(
                f"action {index} is out of range; allowed: 0..{self.action_space.n - 1} "
                f"({', '.join(self.primitive_names)})"
            )
        return index

    def _jittered_scenario(self) -> Scenario:
        if self.object_jitter == 0.0:
            return self.scenario
        objects = []
        for o in self.scenario.objects:
            if not o.held_by_human:
                dx, dy = self.np_random.uniform(-self.object_jitter, self.object_jitter, 2)
                o = replace(o, pos=(o.pos[0] + dx, o.pos[1] + dy, o.pos[2]))
            objects.append(o)
        return replace(self.scenario, objects=tuple(objects))

    def _observation_bounds(self, robot: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
        n = self._blocks[-1][1].stop if self._blocks else 4 * len(self.objects)
        low, high = np.zeros(n), np.ones(n)
        for side, (joints, hand) in zip(self.sides, self._blocks, strict=True):
            arm = aros_model.ArmIndex.build(robot, side)
            low[joints], high[joints] = arm.lower - 0.1, arm.upper + 0.1
            # The hand state (spread, finger) is bounded by the spread and first finger servos.
            ctrl = robot.actuator_ctrlrange[[arm.spread_act, arm.finger_act[0]]]
            low[hand], high[hand] = ctrl[:, 0], ctrl[:, 1]
        return low, high

    def _arm_blocks(self, robot: mujoco.MjModel) -> list[tuple[slice, slice]]:
        """Per arm (``sides``' order): where its joint angles and its hand state lie in the
        observation, sized from the robot description."""
        from aros_sim.robot import arm

        out, start = [], 4 * len(self.objects)
        for side in self.sides:
            desc, index = arm(robot, side)
            joints = slice(start, start + index.n_joints)
            hand = slice(joints.stop, joints.stop + desc.hand.n)
            out.append((joints, hand))
            start = hand.stop
        return out

    def _status(self) -> list[str]:
        ex = self.executor
        out = []
        held = set(ex.held.values())
        for body, (seat_pos, seat_rot) in zip(self._object_bodies, self._seats, strict=True):
            if body in held:
                out.append("in_hand")
            elif ex.human_holds == body:
                out.append("held_by_human")
            elif self._seated(body, seat_pos, seat_rot):
                out.append("inserted")
            else:
                out.append("on_table")
        return out

    def _seated(self, body: int, seat_pos: np.ndarray, seat_rot: np.ndarray) -> bool:
        """The executor's placement test: within 1 cm and 10 deg (axis) of the seat."""
        from aros_sim.execute import MAX_PLACE_M, MAX_PLACE_RAD

        d = self.executor.data
        tilt = axis_angle_between(d.xmat[body].reshape(3, 3)[:, 2], seat_rot[:, 2])
        return bool(
            np.linalg.norm(d.xpos[body] - seat_pos) <= MAX_PLACE_M and tilt <= MAX_PLACE_RAD
        )

    def _observe(self) -> tuple[np.ndarray, list[str]]:
        ex = self.executor
        status = self._status()
        obs = np.zeros(len(self._obs_low))
        for i, s in enumerate(status):
            obs[4 * i + STATUSES.index(s)] = 1.0
        for side, (joints, hand) in zip(self.sides, self._blocks, strict=True):
            obs[joints] = ex.data.qpos[ex.arms[side].qpos]
            obs[hand] = ex.hand_state(side)
        np.clip(obs, self._obs_low, self._obs_high, out=obs)
        return obs.astype(np.float32), status


#: Wall-clock measurements of a movement result; left out of ``info`` so that the same seed and
#: actions give the same ``info`` (``env.unwrapped.last_result`` keeps them).
_TIMINGS = ("plan_cpu_s", "subproblems")


def _deterministic(result):
    """A movement's result without what the machine's speed decides (CPU times), at any
    depth (a grasp choice's candidates carry theirs): the same seed and actions, the same
    info."""
    if isinstance(result, dict):
        return {k: _deterministic(v) for k, v in result.items()
                if k not in _TIMINGS and k != "cpu_s"}
    if isinstance(result, list):
        return [_deterministic(v) for v in result]
    return result
