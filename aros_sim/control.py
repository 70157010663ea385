"""Joint-space PD control of an arm with gravity, bias, damping and inertia feed-forward.

The kind of control comes from the model's actuators (their gain and bias types):

- *torque motors* (ARoS's arms): this controller closes the loop in Python at the physics
  rate (500 Hz with the shipped 2 ms timestep):

      tau = clip(qfrc_bias + M qdd_ref + B qd_ref + Kp (q_ref - q) + Kd (qd_ref - qd),
                 -tau_max, tau_max)

- *position actuators* (most published arm models): the actuator's own servo,
  ``kp (ctrl - q) - kv qd``, closes the loop; the controller offsets its target so that
  the servo applies the same law with the actuator's gains,
  ``ctrl = q_ref + ((kv + B) qd_ref + ff) / kp``, ``ff = qfrc_bias - qfrc_gravcomp +
  M qdd_ref`` (gravity that bodies' ``gravcomp`` already cancels is not fed forward twice).

``qfrc_bias`` (gravity, Coriolis, centrifugal) comes from MuJoCo; ``M qdd_ref`` from
``mj_mulM``; ``B qd_ref`` (with ``PDGains.damping_ff``) cancels the joints' own viscous
damping (``dof_damping``), which otherwise drags every movement behind its reference in
proportion to its speed (about 0.3 deg at reaching speeds, several times what the inertia
terms leave). One controller may drive
several arms at once (one call per physics step for both); it works in place on preallocated
arrays. The hands' actuators are position servos: their commands are finger angles.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from aros_sim.errors import ModelError
from aros_sim.model import ArmIndex


class Drive(Protocol):
    """What the controller needs of an arm (:class:`ArmIndex` and :class:`JointDrive`)."""

    qpos: np.ndarray
    dof: np.ndarray
    arm_act: np.ndarray
    torque_limit: np.ndarray


@dataclass(frozen=True)
class JointDrive:
    """The arm joints of any model and the actuators that drive them, resolved once.

    Attributes:
        qpos, dof: Addresses of the joints.
        arm_act: Per joint, the actuator whose transmission is that joint.
        torque_limit: Per actuator, its control limit (motors) or force limit [N m].
    """

    qpos: np.ndarray
    dof: np.ndarray
    arm_act: np.ndarray
    torque_limit: np.ndarray

    @classmethod
    def from_joints(cls, model: mujoco.MjModel, joints: Sequence[str]) -> JointDrive:
        """Resolve ``joints`` and their actuators; a :class:`ModelError` names a joint no
        actuator drives."""
        ids = [model.joint(j).id for j in joints]
        act = []
        for j, jid in zip(joints, ids, strict=True):
            found = [a for a in range(model.nu)
                     if int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
                     and int(model.actuator_trnid[a, 0]) == jid]
            if not found:
                raise ModelError(f"joint '{j}' has no actuator; the controller needs one "
                                 "per arm joint")
            act.append(found[0])
        act = np.array(act)
        limit = np.where(kinds(model, act) == "position", model.actuator_forcerange[act, 1],
                         model.actuator_ctrlrange[act, 1])
        return cls(np.array([model.jnt_qposadr[j] for j in ids]),
                   np.array([model.jnt_dofadr[j] for j in ids]), act, limit)


def kinds(model: mujoco.MjModel, actuators: np.ndarray) -> np.ndarray:
    """Per actuator, ``"motor"`` (fixed gain, no bias: a torque), ``"position"`` (fixed
    gain ``kp``, affine bias ``-kp q - kv qd``) or ``"other"``."""
    out = []
    for a in np.asarray(actuators, dtype=int):
        fixed = int(model.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
        bias = int(model.actuator_biastype[a])
        kp, b = model.actuator_gainprm[a, 0], model.actuator_biasprm[a]
        if fixed and bias == int(mujoco.mjtBias.mjBIAS_NONE):
            out.append("motor")
        elif fixed and bias == int(mujoco.mjtBias.mjBIAS_AFFINE) and kp > 0 \
                and b[0] == 0 and np.isclose(b[1], -kp):
            out.append("position")
        else:
            out.append("other")
    return np.array(out)


@dataclass(frozen=True)
class PDGains:
    """Per-joint gains of one arm.

    Attributes:
        kp: proportional gains for j1..j7 [N m/rad].
        kd: derivative gains for j1..j7 [N m s/rad].
        damping_ff: add the joints' viscous damping times the reference velocity (the
            executor does; off by default, the law of the environments' MuJoCo-side PD).
    """

    kp: tuple[float, ...] = (1600.0, 1600.0, 900.0, 900.0, 250.0, 250.0, 120.0)
    kd: tuple[float, ...] = (90.0, 90.0, 50.0, 45.0, 10.0, 9.0, 5.0)
    damping_ff: bool = False


class ArmController:
    """PD tracking of the joints of one arm, or of several arms stacked (in the order
    given); indices are resolved once, :meth:`apply` runs every step. The arms' actuators
    must be all torque motors (``gains`` apply) or all position actuators (their own gains
    apply; see the module docstring)."""

    def __init__(self, model: mujoco.MjModel, arm: Drive | Sequence[Drive],
                 gains: PDGains | None = None) -> None:
        arms = (arm,) if isinstance(arm, (ArmIndex, JointDrive)) else tuple(arm)
        gains = gains or PDGains()
        self.model = model
        self.arm = arms[0]
        self.arms = arms
        self.gains = gains
        self._qpos = np.concatenate([a.qpos for a in arms])
        self._dof = np.concatenate([a.dof for a in arms])
        self._act = np.concatenate([a.arm_act for a in arms])
        self._tau_max = np.concatenate([a.torque_limit for a in arms])
        self._tau_min = -self._tau_max
        n = len(self._dof)
        self._err = np.zeros(n)
        self._tmp = np.zeros(n)
        self._acc = np.zeros(model.nv)
        self._force = np.zeros(model.nv)
        self._bound: mujoco.MjData | None = None  # the data whose array views are held
        self._views: tuple[np.ndarray, ...] = ()
        kind = set(kinds(model, self._act).tolist())
        if len(kind) != 1 or kind - {"motor", "position"}:
            raise ModelError(f"the arm actuators are {', '.join(sorted(kind))}; the controller "
                             "drives all torque motors or all position actuators")
        self.mode = kind.pop()
        if self.mode == "position":
            act = self._act
            self._servo_kp = model.actuator_gainprm[act, 0].copy()
            # The servo's damping and the joints' own are fed forward on the reference
            # velocity (the servo's kv would otherwise drag the arm behind it).
            self._servo_kd_ff = -model.actuator_biasprm[act, 2] + model.dof_damping[self._dof]
            limited = model.actuator_ctrllimited[act].astype(bool)
            self._ctrl_lo = np.where(limited, model.actuator_ctrlrange[act, 0], -np.inf)
            self._ctrl_hi = np.where(limited, model.actuator_ctrlrange[act, 1], np.inf)
        else:  # the gain on the reference velocity: Kd, plus the joints' damping if fed forward
            self._kp = np.tile(np.asarray(gains.kp, dtype=float), len(arms))
            self._kd = np.tile(np.asarray(gains.kd, dtype=float), len(arms))
            if len(self._kp) != n:
                raise ModelError(f"PD gains for {len(gains.kp)} joints; the arm has "
                                 f"{n // len(arms)}")
            self._kd_ff = self._kd + (model.dof_damping[self._dof] if gains.damping_ff
                                      else 0.0)

    @property
    def size(self) -> int:
        """Number of joints driven (all arms)."""
        return len(self._dof)

    def apply(
        self,
        data: mujoco.MjData,
        q_ref: np.ndarray,
        qd_ref: np.ndarray | None = None,
        qdd_ref: np.ndarray | None = None,
    ) -> np.ndarray:
        """Write the arm torques into ``data.ctrl`` and return the joint error [rad].

        ``q_ref``, ``qd_ref`` [rad/s] and ``qdd_ref`` [rad/s^2] have one entry per joint;
        the velocity and acceleration default to zero. The returned array is reused by the
        next call: copy it to keep it. (Position actuators: the servo targets.)
        """
        if self.mode == "position":
            return self._apply_position(data, q_ref, qd_ref, qdd_ref)
        err, tmp = self._err, self._tmp
        if data is not self._bound:  # views bound once per data (an attribute costs ~0.3 us)
            self._bound = data
            self._views = (data.qpos, data.qvel, data.qfrc_bias, data.ctrl)
        qpos, qvel, bias, ctrl = self._views
        np.subtract(q_ref, qpos[self._qpos], out=err)
        tau = bias[self._dof]
        np.multiply(self._kp, err, out=tmp)
        tau += tmp
        np.multiply(self._kd, qvel[self._dof], out=tmp)
        tau -= tmp
        if qd_ref is not None:
            np.multiply(self._kd_ff, qd_ref, out=tmp)
            tau += tmp
        if qdd_ref is not None:
            self._acc[self._dof] = qdd_ref
            mujoco.mj_mulM(self.model, data, self._force, self._acc)
            tau += self._force[self._dof]
        np.minimum(tau, self._tau_max, out=tau)
        np.maximum(tau, self._tau_min, out=tau)
        ctrl[self._act] = tau
        return err

    def _apply_position(self, data: mujoco.MjData, q_ref: np.ndarray,
                        qd_ref: np.ndarray | None, qdd_ref: np.ndarray | None) -> np.ndarray:
        """The same law through position servos: their targets, offset by the feed-forward
        (see the module docstring)."""
        err = self._err
        np.subtract(q_ref, data.qpos[self._qpos], out=err)
        ff = data.qfrc_bias[self._dof] - data.qfrc_gravcomp[self._dof]
        if qd_ref is not None:
            ff += self._servo_kd_ff * qd_ref
        if qdd_ref is not None:
            self._acc[self._dof] = qdd_ref
            mujoco.mj_mulM(self.model, data, self._force, self._acc)
            ff += self._force[self._dof]
        target = q_ref + ff / self._servo_kp
        data.ctrl[self._act] = np.clip(target, self._ctrl_lo, self._ctrl_hi)
        return err

    def hold(self, data: mujoco.MjData, q_ref: np.ndarray) -> np.ndarray:
        """Regulate to a fixed posture."""
        return self.apply(data, q_ref)


def set_hand(data: mujoco.MjData, arm: ArmIndex, spread: float, fingers) -> None:
    """Command the hand's servos: spread angle and the three proximal flexion angles [rad]."""
    f = np.broadcast_to(np.asarray(fingers, dtype=float), (3,))
    data.ctrl[arm.hand_act] = (spread, *f)


#: Physics steps between the samples of a phase's feed-forward (interpolated linearly in
#: between: the inverse dynamics of a smooth reference changes little in 50 ms; on a
#: 2 s swing it adds 0.002 deg to 0.010 deg of tracking error, sampled every step).
FEEDFORWARD_EVERY = 25


def pd_servo(act, kp: float, kd: float) -> None:
    """Make the MjSpec actuator ``act`` a PD servo about its control: a fixed gain ``kp``
    and an affine bias ``-kp q - kd qd`` (force = kp (ctrl - q) - kd qd)."""
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.gainprm[0] = kp
    act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    act.biasprm[0:3] = (0.0, -kp, -kd)


def arm_servos(spec: mujoco.MjSpec, joints: Sequence[str], gains: PDGains) -> None:
    """Turn the torque motors of ``joints`` into PD servos evaluated by MuJoCo inside
    ``mj_step``: ``general`` actuators with a fixed gain and an affine bias,

        tau = clip(kp (ctrl - q) - kd qd, -tau_max, tau_max),

    ``tau_max`` the motor's control limit; ``gains`` per arm, repeated for each arm's
    joints in ``joints``. The actuators keep their names; their control
    becomes a joint target, which :class:`ServoTargets` offsets by the feed-forward so that
    the servo applies :class:`ArmController`'s law (see the module docstring)."""
    if len(joints) % len(gains.kp):
        raise ModelError(f"PD gains for {len(gains.kp)} joints; {len(joints)} joints given "
                         "(one arm's joints or several arms', in order)")
    kp, kd = np.resize(gains.kp, len(joints)), np.resize(gains.kd, len(joints))
    by_joint = {a.target: a for a in spec.actuators
                if a.trntype == mujoco.mjtTrn.mjTRN_JOINT}
    for k, joint in enumerate(joints):
        act = by_joint.get(joint)
        if act is None:
            raise ModelError(f"joint '{joint}' has no actuator; the servos need one per joint")
        tau_max = float(act.ctrlrange[1])
        pd_servo(act, kp[k], kd[k])
        act.ctrllimited = False
        act.forcelimited = True
        act.forcerange = (-tau_max, tau_max)


class ServoTargets:
    """Servo targets for a whole phase at once: per physics step, the control that makes
    the arms' PD servos (:func:`arm_servos`) apply :class:`ArmController`'s law,

        ctrl = q_ref + ((kd + B) qd_ref + tau_ff) / kp,

    ``tau_ff`` the inverse dynamics of the reference (``mj_rne``: inertia, Coriolis and
    gravity at ``q_ref``, ``qd_ref``, ``qdd_ref``, plus the joints' armature times
    ``qdd_ref``; Python's controller evaluates the
    gravity and Coriolis terms at the measured state instead, a difference of
    ``dG/dq`` times the tracking error), sampled every :data:`FEEDFORWARD_EVERY` steps
    and interpolated. Gravity lives in this feed-forward rather than in MuJoCo's
    ``gravcomp``: body gravity compensation would also lift the fingers, whose servos
    hold a grasp's squeeze.
    """

    def __init__(self, model: mujoco.MjModel, arms: Sequence[Drive],
                 gains: PDGains | None = None) -> None:
        gains = gains or PDGains(damping_ff=True)
        self.model = model
        self._qpos = np.concatenate([a.qpos for a in arms])
        self._dof = np.concatenate([a.dof for a in arms])
        act = np.concatenate([a.arm_act for a in arms])
        if set(kinds(model, act).tolist()) != {"position"}:
            raise ModelError("ServoTargets needs the arms' actuators as PD servos "
                             "(aros_sim.control.arm_servos)")
        self._kp = model.actuator_gainprm[act, 0].copy()
        self._kv = -model.actuator_biasprm[act, 2] + (
            model.dof_damping[self._dof] if gains.damping_ff else 0.0)
        self._armature = model.dof_armature[self._dof].copy()
        self._scratch = mujoco.MjData(model)
        self._force = np.zeros(model.nv)

    def feedforward(self, data: mujoco.MjData, q: np.ndarray, qd: np.ndarray,
                    qdd: np.ndarray) -> np.ndarray:
        """Inverse dynamics of the arms at each row of (q, qd, qdd) [N m], the rest of the
        model (hands, objects) as in ``data``."""
        m, s, out = self.model, self._scratch, np.empty_like(q)
        s.qpos[:] = data.qpos
        s.qvel[:] = 0.0
        s.qacc[:] = 0.0
        for k in range(len(q)):
            s.qpos[self._qpos] = q[k]
            s.qvel[self._dof] = qd[k]
            s.qacc[self._dof] = qdd[k]
            mujoco.mj_kinematics(m, s)
            mujoco.mj_comPos(m, s)
            mujoco.mj_comVel(m, s)
            mujoco.mj_rne(m, s, 1, self._force)
            out[k] = self._force[self._dof]
        return out + self._armature * qdd  # mj_rne leaves the rotors' inertia out

    def targets(self, data: mujoco.MjData, q: np.ndarray, qd: np.ndarray | None = None,
                qdd: np.ndarray | None = None, every: int = FEEDFORWARD_EVERY) -> np.ndarray:
        """The servo targets (n, joints) for the reference rows ``q`` [rad], ``qd``
        [rad/s] and ``qdd`` [rad/s^2] (zero if None), one row per physics step."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        qd = np.zeros_like(q) if qd is None else np.atleast_2d(qd)
        qdd = np.zeros_like(q) if qdd is None else np.atleast_2d(qdd)
        n = len(q)
        still = not qd.any() and not qdd.any() and not np.ptp(q, axis=0).any()
        if still:  # a hold: one feed-forward for every step
            return np.broadcast_to(q[0] + self.feedforward(data, q[:1], qd[:1], qdd[:1])[0]
                                   / self._kp, q.shape).copy()
        knots = np.unique(np.append(np.arange(0, n, max(1, every)), n - 1))
        ff = self.feedforward(data, q[knots], qd[knots], qdd[knots])
        if len(knots) < n:
            rows = np.arange(n)
            ff = np.column_stack([np.interp(rows, knots, ff[:, j]) for j in range(ff.shape[1])])
        return q + (self._kv * qd + ff) / self._kp
