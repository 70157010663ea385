"""Joint-space PD control of ARoS's arms with gravity, bias, damping and inertia feed-forward.

The arm actuators are torque motors; this controller closes the loop in Python at the physics
rate (500 Hz with the shipped 2 ms timestep):

    tau = clip(qfrc_bias + M qdd_ref + B qd_ref + Kp (q_ref - q) + Kd (qd_ref - qd),
               -tau_max, tau_max)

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

import mujoco
import numpy as np

from aros_sim.model import ArmIndex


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
    """PD tracking of the 7 joints of one arm, or of several arms stacked (7 per arm, in the
    order given); indices are resolved once, :meth:`apply` runs every step."""

    def __init__(self, model: mujoco.MjModel, arm: ArmIndex | Sequence[ArmIndex],
                 gains: PDGains | None = None) -> None:
        arms = (arm,) if isinstance(arm, ArmIndex) else tuple(arm)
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
        self._kp = np.tile(np.asarray(gains.kp, dtype=float), len(arms))
        self._kd = np.tile(np.asarray(gains.kd, dtype=float), len(arms))
        # Gain on the reference velocity: Kd, plus the joints' damping when it is fed forward.
        self._kd_ff = self._kd + (model.dof_damping[self._dof] if gains.damping_ff else 0.0)
        self._err = np.zeros(n)
        self._tmp = np.zeros(n)
        self._acc = np.zeros(model.nv)
        self._force = np.zeros(model.nv)
        self._bound: mujoco.MjData | None = None  # the data whose array views are held
        self._views: tuple[np.ndarray, ...] = ()

    @property
    def size(self) -> int:
        """Number of joints driven (7 per arm)."""
        return len(self._dof)

    def apply(
        self,
        data: mujoco.MjData,
        q_ref: np.ndarray,
        qd_ref: np.ndarray | None = None,
        qdd_ref: np.ndarray | None = None,
    ) -> np.ndarray:
        """Write the arm torques into ``data.ctrl`` and return the joint error [rad].

        ``q_ref``, ``qd_ref`` [rad/s] and ``qdd_ref`` [rad/s^2] have 7 entries per arm; the
        velocity and acceleration default to zero. The returned array is reused by the next
        call: copy it to keep it.
        """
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

    def hold(self, data: mujoco.MjData, q_ref: np.ndarray) -> np.ndarray:
        """Regulate to a fixed posture."""
        return self.apply(data, q_ref)


def set_hand(data: mujoco.MjData, arm: ArmIndex, spread: float, fingers) -> None:
    """Command the hand's servos: spread angle and the three proximal flexion angles [rad]."""
    f = np.broadcast_to(np.asarray(fingers, dtype=float), (3,))
    data.ctrl[arm.hand_act] = (spread, *f)
