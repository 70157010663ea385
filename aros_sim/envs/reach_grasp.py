"""``ARoS/ReachGrasp-v0``: joint-level reach, grasp and lift of one object with ARoS's right arm.

The agent moves the joint position targets of the right arm (7) and hand (spread and three
finger flexions) by bounded increments. The arm's targets are tracked by the project's
gravity-compensated PD law (gains :class:`aros_sim.control.PDGains`) closed at every physics
step, either inside MuJoCo (``controller="native"``, the default: the law built into the arm's
actuators by :func:`aros_sim.envs.lean_scene.add_native_pd`, so that ``frame_skip`` physics
steps are one ``mj_step`` call) or in Python by :class:`aros_sim.control.ArmController`
(``controller="python"``: exact Coriolis compensation, about 15 us of Python per physics
step). The hand's targets go to its position servos. The physics runs in the lean scene of
:mod:`aros_sim.envs.lean_scene`.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces

from aros_sim import model as aros_model
from aros_sim import names
from aros_sim.control import ArmController, PDGains, set_hand
from aros_sim.envs.display import EnvDisplay, warn_no_render_mode
from aros_sim.envs.lean_scene import (
    OBSTACLE_PREFIX,
    TARGET,
    LeanSceneConfig,
    build_lean_spec,
    feedforward_actuator,
    home_qpos,
)
from aros_sim.errors import EnvError
from aros_sim.objects import PRIMITIVE_KINDS, half_height, shape_for

if TYPE_CHECKING:
    from aros_sim.envs.expert import ExpertDemo

log = logging.getLogger(__name__)

TABLE_TOP_Z = 0.900
#: Bodies whose contact with the working arm ends an episode (besides obstacles).
FORBIDDEN_BODIES = ("table", "base")
UPRIGHT_KINDS = (*PRIMITIVE_KINDS, "wheel", "nut")
CONTROLLERS = ("native", "python")
#: Observation bounds [rad/s, rad/s, m]; observations are clipped into them.
MAX_ARM_VELOCITY = 30.0
MAX_HAND_VELOCITY = 60.0
MAX_RELATIVE_DISTANCE = 3.0
# Row-major 3x3 indices of a rotation matrix's first two columns (the 6D orientation).
_FIRST_TWO_COLUMNS = np.array([0, 3, 6, 1, 4, 7])


@dataclass(frozen=True, eq=False)
class ActionLayout:
    """What each action (and joint target) index drives, read from the robot description.

    Attributes:
        side: the working arm.
        arm_joints: the arm's joints, in the action's order.
        hand_joints: the joints the hand's servos drive: spread, then one flexion per finger.
        lower: lower bounds of the joint targets (joint ranges, servo ranges) [rad].
        upper: upper bounds of the joint targets [rad].
        step: target increment of a unit action per index [rad].
    """

    side: str
    arm_joints: tuple[str, ...]
    hand_joints: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    step: np.ndarray

    @property
    def n_arm(self) -> int:
        return len(self.arm_joints)

    @property
    def n(self) -> int:
        """Number of actions."""
        return len(self.arm_joints) + len(self.hand_joints)

    @property
    def arm(self) -> slice:
        return slice(0, self.n_arm)

    @property
    def hand(self) -> slice:
        return slice(self.n_arm, self.n)

    @property
    def spread(self) -> int:
        return self.n_arm

    @property
    def fingers(self) -> slice:
        return slice(self.n_arm + 1, self.n)


def observation_slices(layout: ActionLayout, n_fingers: int,
                       n_obstacles: int) -> dict[str, slice]:
    """Where each part of the observation lies (the class docstring's table, for ARoS)."""
    sizes = {
        "angles": layout.n, "velocities": layout.n, "targets": layout.n,
        "palm_pos": 3, "palm_rot": 6, "object_pos": 3, "object_rot": 6,
        "contacts": n_fingers, "obstacles": 3 * n_obstacles,
    }  # fmt: skip
    out, start = {}, 0
    for part, size in sizes.items():
        out[part] = slice(start, start + size)
        start += size
    return out


@dataclass(frozen=True)
class _DataViews:
    """Views into one ``MjData``'s arrays that a step reads and writes, bound once (an
    ``MjData`` attribute makes a new array view at each access; its buffers never move)."""

    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    act: np.ndarray
    mocap_pos: np.ndarray
    palm_pos: np.ndarray
    palm_xmat: np.ndarray  # row-major, 9
    palm_rot: np.ndarray  # the same, (3, 3)
    object_pos: np.ndarray
    object_rot: np.ndarray  # (3, 3)

    @classmethod
    def bind(cls, data: mujoco.MjData, palm_site: int, body: int) -> _DataViews:
        return cls(data.qpos, data.qvel, data.ctrl, data.act, data.mocap_pos,
                   data.site_xpos[palm_site], data.site_xmat[palm_site],
                   data.site_xmat[palm_site].reshape(3, 3), data.xpos[body],
                   data.xmat[body].reshape(3, 3))


def has_display() -> bool:
    """Whether an on-screen window can be opened (for ``render_mode="human"``)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


#: ``human`` is offered only where a display exists, so that ``check_env`` can try every mode.
RENDER_MODES = ["rgb_array", "human"] if has_display() else ["rgb_array"]


class ReachGraspEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """Reach for an object on the table, grasp it and lift it 5 cm with ARoS's right arm.

    ## Action space

    ``Box(-1, 1, (11,), float32)``: increments of the joint position targets, scaled by
    ``max_arm_speed * dt`` (arm) and ``max_hand_speed * dt`` (hand) and clipped to the joint
    ranges. Targets start at the measured posture on reset. Values outside [-1, 1] are clipped;
    an action of the wrong shape or with a NaN/inf raises :class:`aros_sim.errors.EnvError`.

    | index | target | unit |
    |---|---|---|
    | 0-6 | right arm joints j1..j7 | rad (per step: ``max_arm_speed * dt``) |
    | 7 | spread of fingers 1 and 2 | rad (per step: ``max_hand_speed * dt``) |
    | 8-10 | proximal flexion of fingers 1, 2, 3 | rad (per step: ``max_hand_speed * dt``) |

    ``env.unwrapped.layout`` (:class:`ActionLayout`) names the joint behind each index, its
    bounds and step, as read from the robot description (:mod:`aros_sim.robot`).

    ## Observation space

    ``Box(low, high, (54 + 3 * n_obstacles,), float32)`` with finite bounds (joint ranges,
    +-30 rad/s arm and +-60 rad/s hand velocities, +-3 m relative positions; values are clipped
    into them). Frames are the world frame (robot faces -x, z up) or the palm frame
    (``right_palm`` site: z is the approach direction).

    | index | observation | frame / unit |
    |---|---|---|
    | 0-6 | arm joint angles j1..j7 | rad |
    | 7-10 | hand joint angles: spread, f1, f2, f3 proximal | rad |
    | 11-17 | arm joint velocities | rad/s |
    | 18-21 | hand joint velocities | rad/s |
    | 22-32 | current joint targets (as the action's order) | rad |
    | 33-35 | palm position | world, m |
    | 36-41 | palm orientation: first two columns of its rotation matrix | world |
    | 42-44 | object centre relative to the palm | palm frame, m |
    | 45-50 | object orientation relative to the palm (first two columns) | palm frame |
    | 51-53 | contact of fingers 1, 2, 3 with the object (0 or 1) | - |
    | 54- | each obstacle's centre relative to the palm (3 per obstacle) | palm frame, m |

    ## Rewards

    ``reward = reach + grasp + lift + success - collision - ctrl`` (each term in ``info`` as
    ``reward_<term>``):

    - reach: ``reach_weight * (1 - tanh(reach_scale * d))``, ``d`` the distance from the grasp
      point (``grasp_point_offset`` ahead of the palm) to the object centre [m];
    - grasp: ``grasp_weight * (fingers touching the object) / 3``;
    - lift: ``lift_weight * clip(lift / lift_height, 0, 1)`` while grasped (finger 3 and
      finger 1 or 2 on the object), ``lift`` the object's rise above its start height [m];
    - success: ``success_reward`` once, on success;
    - collision: ``collision_penalty`` on a step ending with the arm or hand touching the
      table, the base or an obstacle;
    - ctrl: ``ctrl_cost_weight * |action|^2``.

    ## Episode end

    Terminated on success (object ``lift_height`` above its start while grasped, for
    ``hold_time`` seconds), on a collision (if ``terminate_on_collision``) or when the object
    falls off the table. Truncated by the ``TimeLimit`` of the registration (300 steps, 6 s at
    the default 50 Hz).

    ## Reset

    ``reset(seed=...)`` puts the arm at its park posture and the object at a uniformly random
    position in ``object_region`` and yaw in ``object_yaw_range``; obstacles (``n_obstacles``)
    at random positions in ``obstacle_region`` at least ``obstacle_clearance`` from the object.
    ``options`` may fix ``object_xy`` [m] and ``object_yaw`` [rad].

    ## Expert

    :meth:`expert_demo` / :meth:`expert_actions` plan the project planner's human-like
    reach-to-grasp, closing and lift for the current episode and return it as actions
    (:mod:`aros_sim.envs.expert`).

    ## Control and speed

    ``frame_skip`` physics steps of 2 ms per action (10: 50 Hz; 25: 20 Hz). ``controller``:
    ``"native"`` (default, the PD inside MuJoCo) or ``"python"`` (ArmController); see the
    module docstring.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 50}

    def __init__(
        self,
        frame_skip: int = 10,
        object_kind: str = "cylinder",
        object_size: tuple[float, ...] | None = (0.06, 0.06),
        object_mass: float | None = 0.15,
        object_region: tuple[tuple[float, float], tuple[float, float]] = (
            (-0.70, -0.50),
            (0.40, 0.60),
        ),
        object_yaw_range: tuple[float, float] = (-math.pi, math.pi),
        n_obstacles: int = 0,
        obstacle_region: tuple[tuple[float, float], tuple[float, float]] = (
            (-0.75, -0.40),
            (0.30, 0.70),
        ),
        obstacle_clearance: float = 0.15,
        max_arm_speed: float = 2.5,
        max_hand_speed: float = 4.0,
        reach_weight: float = 1.0,
        grasp_weight: float = 1.0,
        lift_weight: float = 2.0,
        success_reward: float = 10.0,
        collision_penalty: float = 5.0,
        ctrl_cost_weight: float = 0.01,
        reach_scale: float = 10.0,
        grasp_point_offset: float = 0.06,
        lift_height: float = 0.05,
        hold_time: float = 0.5,
        terminate_on_collision: bool = True,
        reset_noise_scale: float = 0.0,
        controller: str = "native",
        render_mode: str | None = None,
        camera: str = "front",
        width: int = 640,
        height: int = 480,
    ) -> None:
        if not isinstance(frame_skip, int | np.integer) or frame_skip < 1:
            raise EnvError(f"frame_skip must be a positive integer, got {frame_skip!r}")
        if controller not in CONTROLLERS:
            raise EnvError(
                f"controller '{controller}' is not supported; allowed: {', '.join(CONTROLLERS)}"
            )
        if object_kind not in UPRIGHT_KINDS:
            raise EnvError(
                f"object_kind '{object_kind}' is not supported; allowed: {', '.join(UPRIGHT_KINDS)}"
            )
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
        if n_obstacles < 0:
            raise EnvError(f"n_obstacles must be >= 0, got {n_obstacles}")
        self.frame_skip = int(frame_skip)
        self.object_region = np.asarray(object_region, dtype=float)
        self.object_yaw_range = tuple(float(v) for v in object_yaw_range)
        self.n_obstacles = int(n_obstacles)
        self.obstacle_region = np.asarray(obstacle_region, dtype=float)
        self.obstacle_clearance = float(obstacle_clearance)
        self.reach_weight = reach_weight
        self.grasp_weight = grasp_weight
        self.lift_weight = lift_weight
        self.success_reward = success_reward
        self.collision_penalty = collision_penalty
        self.ctrl_cost_weight = ctrl_cost_weight
        self.reach_scale = reach_scale
        self.grasp_point_offset = grasp_point_offset
        self.lift_height = lift_height
        self.hold_time = hold_time
        self.terminate_on_collision = terminate_on_collision
        self.reset_noise_scale = reset_noise_scale
        self.render_mode = render_mode
        self.camera = camera
        self.width, self.height = int(width), int(height)

        size = None if object_kind in ("wheel", "nut") else object_size
        self.object_shape = shape_for(object_kind, size, object_mass)
        self.object_half_height = half_height(self.object_shape)
        self.controller_kind = controller
        self.scene_config = LeanSceneConfig(
            n_obstacles=self.n_obstacles,
            native_pd=PDGains() if controller == "native" else None,
        )
        spec = build_lean_spec(self.object_shape, self.scene_config)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self._resolve_indices()
        self._views = _DataViews.bind(self.data, self.arm.palm_site, self._object_body)
        # The step's writes by slices where the indices run consecutively (cheaper than
        # fancy indexing), else by the index arrays.
        self._ctrl_hand = aros_model.as_slice(self.arm.hand_act)
        if self.scene_config.native_pd is not None:
            self._ctrl_arm = aros_model.as_slice(self.arm.arm_act)
            self._ctrl_ff = aros_model.as_slice(self._ff_act)
            self._act_arm = aros_model.as_slice(self._arm_actadr)

        self.dt = self.model.opt.timestep * self.frame_skip
        fps = round(1.0 / self.dt)
        if fps != self.metadata["render_fps"]:
            self.metadata = {**self.metadata, "render_fps": fps}
        self.hold_steps = max(1, math.ceil(self.hold_time / self.dt - 1e-9))
        self.layout = self._action_layout(max_arm_speed, max_hand_speed)
        self._step_size = self.layout.step
        n_actions = self.layout.n
        # Bound once: the layout's properties build a new slice at every access.
        self._arm_part, self._hand_part = self.layout.arm, self.layout.hand
        self._action_shape = (n_actions,)
        self.action_space = spaces.Box(-1.0, 1.0, (n_actions,), np.float32)
        self._slices = observation_slices(self.layout, len(self.arm.finger_bodies),
                                          self.n_obstacles)
        n_obs = self._slices["obstacles"].stop
        self._obs_low, self._obs_high = self._observation_bounds(n_obs)
        self.observation_space = spaces.Box(
            self._obs_low.astype(np.float32), self._obs_high.astype(np.float32), dtype=np.float32
        )

        n_arm = self.arm.n_joints
        self._target = np.zeros(n_actions)
        self._start = np.zeros(n_arm)
        self._action = np.zeros(n_actions)  # the clipped action (float64)
        self._obs = np.zeros(n_obs)
        # The observation's parts as views of it, bound once; the rotations' first two
        # columns as (2, 3) blocks (row j: column j), written by one matmul each.
        obs, sl = self._obs, self._slices
        self._obs_parts = {part: obs[sl[part]] for part in sl}
        self._obs_palm_cols = obs[sl["palm_rot"]].reshape(2, 3)
        self._obs_object_cols = obs[sl["object_rot"]].reshape(2, 3)
        self._palm_cols = self._views.palm_rot[:, :2].T
        self._object_cols = self._views.object_rot[:, :2].T
        self._gap = np.zeros(3)
        self._flags = np.zeros(len(self.arm.finger_bodies))
        self._frac = (np.arange(1, self.frame_skip + 1) / self.frame_skip)[:, None]
        self._arm_ref = np.zeros((self.frame_skip, n_arm))
        self._arm_vel = np.zeros(n_arm)
        self._target_inc = np.zeros(n_actions)
        self._object_z0 = 0.0
        self._held_steps = 0
        self._collision = False
        self._display = (EnvDisplay(render_mode, self.camera, (self.width, self.height))
                         if render_mode else None)
        if render_mode == "rgb_array":
            from aros_sim.render import ensure_gl_backend

            ensure_gl_backend()

    # ------------------------------------------------------------------ set-up

    def _resolve_indices(self) -> None:
        m = self.model
        side = self.scene_config.side
        self.arm = aros_model.ArmIndex.build(m, side)
        self.controller = ArmController(m, self.arm)
        if self.scene_config.native_pd is not None:
            self._arm_actadr = m.actuator_actadr[self.arm.arm_act].copy()
            self._ff_act = np.array(
                [
                    aros_model.name_to_id(
                        m, mujoco.mjtObj.mjOBJ_ACTUATOR, feedforward_actuator(j), "actuator"
                    )
                    for j in names.arm_joints(side)
                ]
            )
            self._kd = np.asarray(self.scene_config.native_pd.kd, dtype=float)
        home = home_qpos()
        self._home_arm = np.array([home[j] for j in names.arm_joints(side)])
        self._home_hand_qpos = np.array([home[j] for j in names.hand_joints(side)])
        # Hand joints of the action/observation: those the hand's servos drive.
        self._hand_qpos = self.arm.servo_qpos
        self._hand_dof = self.arm.servo_dof
        self._obs_qpos = np.concatenate([self.arm.qpos, self._hand_qpos])
        self._obs_dof = np.concatenate([self.arm.dof, self._hand_dof])
        self._hand_lower = m.actuator_ctrlrange[self.arm.hand_act, 0].copy()
        self._hand_upper = m.actuator_ctrlrange[self.arm.hand_act, 1].copy()
        self._lower = np.concatenate([self.arm.lower, self._hand_lower])
        self._upper = np.concatenate([self.arm.upper, self._hand_upper])

        body = mujoco.mjtObj.mjOBJ_BODY
        self._object_body = aros_model.name_to_id(m, body, TARGET, "body")
        free = aros_model.name_to_id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{TARGET}_free", "joint")
        self._object_qpos = int(m.jnt_qposadr[free])
        self._object_dof = int(m.jnt_dofadr[free])
        self._obstacle_mocap = np.array(
            [
                m.body_mocapid[aros_model.name_to_id(m, body, f"{OBSTACLE_PREFIX}{k}", "body")]
                for k in range(self.n_obstacles)
            ],
            dtype=int,
        )

        # Per-geom lookup tables, so contacts are classified with array indexing.
        geom_body = m.geom_bodyid
        robot_bodies = set(self.arm.arm_bodies.tolist()) | set(self.arm.hand_bodies.tolist())
        forbidden = {aros_model.name_to_id(m, body, b, "body") for b in FORBIDDEN_BODIES}
        forbidden |= {
            aros_model.name_to_id(m, body, f"{OBSTACLE_PREFIX}{k}", "body")
            for k in range(self.n_obstacles)
        }
        self._geom_robot = np.isin(geom_body, list(robot_bodies))
        self._geom_forbidden = np.isin(geom_body, list(forbidden))
        self._geom_target = geom_body == self._object_body
        self._geom_finger = np.zeros(m.ngeom, dtype=int)
        for k, links in enumerate(self.arm.finger_bodies, start=1):
            self._geom_finger[np.isin(geom_body, links)] = k

    def _action_layout(self, max_arm_speed: float, max_hand_speed: float) -> ActionLayout:
        m, arm = self.model, self.arm
        n_hand = len(arm.hand_act)
        return ActionLayout(
            side=arm.side,
            arm_joints=names.arm_joints(arm.side),
            hand_joints=tuple(m.joint(j).name for j in m.actuator_trnid[arm.hand_act, 0]),
            lower=self._lower.copy(),
            upper=self._upper.copy(),
            step=np.concatenate([np.full(arm.n_joints, max_arm_speed * self.dt),
                                 np.full(n_hand, max_hand_speed * self.dt)]),
        )

    def _observation_bounds(self, n_obs: int) -> tuple[np.ndarray, np.ndarray]:
        """Finite bounds of every observation (values are clipped into them)."""
        low, high = np.empty(n_obs), np.empty(n_obs)
        lower, upper, sl = self._lower, self._upper, self._slices
        velocity = np.where(np.arange(len(lower)) < self.arm.n_joints,
                            MAX_ARM_VELOCITY, MAX_HAND_VELOCITY)
        bounds = {
            "angles": (lower - 0.1, upper + 0.1),  # soft limits may be overshot a little
            "velocities": (-velocity, velocity),
            "targets": (lower, upper),
            "palm_pos": ((-2.0, -2.0, 0.0), (2.0, 2.0, 3.0)),
            "palm_rot": (-1.0, 1.0),
            "object_pos": (-MAX_RELATIVE_DISTANCE, MAX_RELATIVE_DISTANCE),
            "object_rot": (-1.0, 1.0),
            "contacts": (0.0, 1.0),
            "obstacles": (-MAX_RELATIVE_DISTANCE, MAX_RELATIVE_DISTANCE),
        }
        for part, (lo, hi) in bounds.items():
            low[sl[part]], high[sl[part]] = lo, hi
        return low, high

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"object_xy", "object_yaw"}
        if unknown:
            raise EnvError(
                f"unknown reset option(s) {sorted(unknown)}; allowed: object_xy, object_yaw"
            )
        m, d, rng = self.model, self.data, self.np_random
        mujoco.mj_resetData(m, d)
        noise = self.reset_noise_scale * rng.uniform(-1.0, 1.0, self.arm.n_joints)
        d.qpos[self.arm.qpos] = np.clip(self._home_arm + noise, self.arm.lower, self.arm.upper)
        d.qpos[self.arm.hand_qpos] = self._home_hand_qpos

        region = self.object_region
        xy = rng.uniform(region[:, 0], region[:, 1])
        yaw = rng.uniform(*self.object_yaw_range)
        if "object_xy" in options:
            xy = np.asarray(options["object_xy"], dtype=float)
            if xy.shape != (2,) or not np.all(np.isfinite(xy)):
                raise EnvError(f"options['object_xy'] must be 2 finite numbers [m], got {xy}")
        if "object_yaw" in options:
            yaw = float(options["object_yaw"])
        z = TABLE_TOP_Z + self.object_half_height + 1e-3
        qa = self._object_qpos
        d.qpos[qa : qa + 3] = (xy[0], xy[1], z)
        d.qpos[qa + 3 : qa + 7] = (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))
        self._place_obstacles(xy)

        lay = self.layout
        self._target[lay.arm] = d.qpos[self.arm.qpos]
        self._target[lay.hand] = d.qpos[self._hand_qpos]
        if self.controller_kind == "native":
            d.act[self._arm_actadr] = self._target[lay.arm]
        set_hand(d, self.arm, self._target[lay.spread], self._target[lay.fingers])
        mujoco.mj_forward(m, d)
        self._object_z0 = TABLE_TOP_Z + self.object_half_height  # resting height
        self._held_steps = 0
        obs = self._observe()
        info = {"object_xy": xy.copy(), "object_yaw": yaw}
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = self._check_action(action)
        m, d = self.model, self.data
        arm_part, hand_part = self._arm_part, self._hand_part
        target, start = self._target, self._start
        start[:] = target[arm_part]
        # ufuncs rather than np.clip: its Python-level wrapper costs more than the clipping
        np.multiply(a, self._step_size, out=self._target_inc)
        target += self._target_inc
        np.minimum(target, self._upper, out=target)
        np.maximum(target, self._lower, out=target)
        # Ramp the arm's reference across the control period (velocity feed-forward included)
        # rather than stepping it, so that the PD does not kick at the control rate.
        delta = target[arm_part] - start
        np.divide(delta, self.dt, out=self._arm_vel)
        v = self._views
        v.ctrl[self._ctrl_hand] = target[hand_part]  # as set_hand(): spread, then fingers
        if self.controller_kind == "native":
            # One control for all frame_skip physics steps, which run in one call.
            v.ctrl[self._ctrl_arm] = self._arm_vel
            v.ctrl[self._ctrl_ff] = self._kd * self._arm_vel
            mujoco.mj_step(m, d, self.frame_skip)
            v.act[self._act_arm] = target[arm_part]  # drop the integrator's rounding
        else:
            np.multiply(self._frac, delta, out=self._arm_ref)
            self._arm_ref += start
            controller, arm_ref, arm_vel = self.controller, self._arm_ref, self._arm_vel
            for k in range(self.frame_skip):
                controller.apply(d, arm_ref[k], arm_vel)
                mujoco.mj_step(m, d)

        obs = self._observe()
        flags = self._flags
        collision = self._collision
        distance = self._grasp_distance()
        grasped = bool(flags[2] and (flags[0] or flags[1]))
        object_z = float(v.object_pos[2])
        lift = object_z - self._object_z0
        lifted = grasped and lift >= self.lift_height
        self._held_steps = self._held_steps + 1 if lifted else 0
        success = self._held_steps >= self.hold_steps
        dropped = object_z < TABLE_TOP_Z - 0.05

        terms = {
            "reward_reach": self.reach_weight * (1.0 - math.tanh(self.reach_scale * distance)),
            "reward_grasp": self.grasp_weight * float(np.add.reduce(flags)) / len(flags),
            "reward_lift": (
                self.lift_weight * min(max(lift / self.lift_height, 0.0), 1.0) if grasped else 0.0
            ),
            "reward_success": self.success_reward if success else 0.0,
            "reward_collision": -self.collision_penalty if collision else 0.0,
            "reward_ctrl": -self.ctrl_cost_weight * float(a @ a),
        }
        reward = float(sum(terms.values()))
        terminated = success or dropped or (collision and self.terminate_on_collision)
        info = {
            **terms,
            "is_success": success,
            "grasped": grasped,
            "collision": collision,
            "object_dropped": dropped,
            "lift": lift,
            "distance": distance,
            "finger_contacts": flags.copy(),
        }
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            warn_no_render_mode()
            return None
        return self._display.show(self.model, self.data)

    def close(self) -> None:
        if self._display is not None:
            self._display.close()

    # ------------------------------------------------------------------ helpers

    @property
    def joint_targets(self) -> np.ndarray:
        """The current joint targets (a copy), in the action's order [rad]."""
        return self._target.copy()

    @property
    def step_size(self) -> np.ndarray:
        """Target increment of a unit action per joint, in the action's order [rad]."""
        return self._step_size.copy()

    def expert_demo(self, **kwargs: Any) -> ExpertDemo:
        """Plan a human-like demonstration for the current episode (see
        :class:`aros_sim.envs.expert.PlannerExpert`; ``kwargs`` go to it). Call after reset."""
        from aros_sim.envs.expert import PlannerExpert

        return PlannerExpert(self, **kwargs).plan()

    def expert_actions(self, **kwargs: Any) -> np.ndarray:
        """The planner's demonstration for the current episode as an (n, actions) array;
        raises :class:`aros_sim.errors.EnvError` if it cannot be planned."""
        from aros_sim.envs.expert import check_demo

        demo = self.expert_demo(**kwargs)
        check_demo(demo)
        return demo.actions

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The object's world position [m] and quaternion (w, x, y, z)."""
        b = self._object_body
        return self.data.xpos[b].copy(), self.data.xquat[b].copy()

    @property
    def object_body(self) -> int:
        """Body id of the object to grasp."""
        return self._object_body

    def object_geoms(self) -> np.ndarray:
        """Geom ids of the object to grasp."""
        return np.flatnonzero(self._geom_target)

    def robot_geoms(self) -> np.ndarray:
        """Geom ids of the working arm and its hand."""
        return np.flatnonzero(self._geom_robot)

    def _check_action(self, action: np.ndarray) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self._action_shape:
            raise EnvError(f"action must have shape {self._action_shape}, got {a.shape}")
        # A NaN or an inf makes the sum non-finite; a cheap first test (huge finite values
        # may overflow it too: then the indices tell).
        if not math.isfinite(np.add.reduce(a)):
            bad = np.flatnonzero(~np.isfinite(a)).tolist()
            if bad:
                raise EnvError(
                    f"action has non-finite values at indices {bad}: {a[bad].tolist()}")
        out = self._action
        np.minimum(a, 1.0, out=out)
        return np.maximum(out, -1.0, out=out)

    def _place_obstacles(self, object_xy: np.ndarray) -> None:
        if self.n_obstacles == 0:
            return
        d, rng, region = self.data, self.np_random, self.obstacle_region
        half_z = 0.5 * self.scene_config.obstacle_size[2]
        placed: list[np.ndarray] = [object_xy]
        for mocap in self._obstacle_mocap:
            for _ in range(100):
                xy = rng.uniform(region[:, 0], region[:, 1])
                if all(np.linalg.norm(xy - p) >= self.obstacle_clearance for p in placed):
                    break
            else:
                log.warning(
                    "no obstacle position %.2f m clear of the others", self.obstacle_clearance
                )
            placed.append(xy)
            d.mocap_pos[mocap] = (xy[0], xy[1], TABLE_TOP_Z + half_z)
            d.mocap_quat[mocap] = (1.0, 0.0, 0.0, 0.0)

    def _observe(self) -> np.ndarray:
        """The observation; also classifies this state's contacts (flags and collision)."""
        v, parts, gap = self._views, self._obs_parts, self._gap
        parts["angles"][:] = v.qpos[self._obs_qpos]
        parts["velocities"][:] = v.qvel[self._obs_dof]
        parts["targets"][:] = self._target
        palm_pos, palm_rot = v.palm_pos, v.palm_rot
        parts["palm_pos"][:] = palm_pos
        self._obs_palm_cols[:] = self._palm_cols
        np.subtract(v.object_pos, palm_pos, out=gap)
        np.matmul(gap, palm_rot, out=parts["object_pos"])
        # (R_palm^T R_object)'s column j is R_palm^T r_j: as a row, r_j^T R_palm.
        np.matmul(self._object_cols, palm_rot, out=self._obs_object_cols)
        self._classify_contacts()
        parts["contacts"][:] = self._flags
        if self.n_obstacles:
            rel = v.mocap_pos[self._obstacle_mocap] - palm_pos
            parts["obstacles"][:] = (rel @ palm_rot).ravel()
        obs = self._obs
        # ufuncs rather than np.clip (see step)
        np.minimum(obs, self._obs_high, out=obs)
        np.maximum(obs, self._obs_low, out=obs)
        return obs.astype(np.float32)

    def _classify_contacts(self) -> None:
        """Finger-object contact flags and arm-obstacle collision of the current contacts."""
        flags = self._flags
        flags[:] = 0.0
        self._collision = False
        if self.data.ncon == 0:
            return
        g = self.data.contact.geom
        target = self._geom_target[g]
        if target.any():
            finger = self._geom_finger[g]
            hits = np.concatenate([finger[target[:, 1], 0], finger[target[:, 0], 1]])
            flags[hits[hits > 0] - 1] = 1.0
        robot, forbidden = self._geom_robot[g], self._geom_forbidden[g]
        self._collision = bool(
            ((robot[:, 0] & forbidden[:, 1]) | (robot[:, 1] & forbidden[:, 0])).any()
        )

    def _grasp_distance(self) -> float:
        """Distance from the grasp point (ahead of the palm, on its z axis) to the object [m];
        right after :meth:`_observe` (it takes the palm-to-object gap that left)."""
        v = self._views
        gap = self._gap
        gap -= self.grasp_point_offset * v.palm_xmat[2::3]
        return math.sqrt(gap @ gap)
