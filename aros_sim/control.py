"""Joint-space PD control of ARoS's arms with gravity, bias and inertia feed-forward.

The arm actuators are torque motors; this controller closes the loop in Python at the physics
rate (500 Hz with the shipped 2 ms timestep):

    tau = clip(qfrc_bias + M qdd_ref + Kp (q_ref - q) + Kd (qd_ref - qd), -tau_max, tau_max)

``qfrc_bias`` (gravity, Coriolis, centrifugal) comes from MuJoCo; ``M qdd_ref`` from
``mj_mulM``. The hands' actuators are position servos: their commands are finger angles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from aros_sim.model import ArmIndex


@dataclass(frozen=True)
class PDGains:
    """Per-joint gains of one arm.

    Attributes:
        kp: proportional gains for j1..j7 [N m/rad].
        kd: derivative gains for j1..j7 [N m s/rad].
    """

    kp: tuple[float, ...] = (1600.0, 1600.0, 900.0, 900.0, 250.0, 250.0, 120.0)
    kd: tuple[float, ...] = (90.0, 90.0, 50.0, 45.0, 10.0, 9.0, 5.0)


@dataclass
class ArmController:
    """PD tracking of one arm's 7 joints; resolve indices once, call :meth:`apply` every step."""

    model: mujoco.MjModel
    arm: ArmIndex
    gains: PDGains = field(default_factory=PDGains)

    def __post_init__(self) -> None:
        self._kp = np.asarray(self.gains.kp, dtype=float)
        self._kd = np.asarray(self.gains.kd, dtype=float)
        self._acc = np.zeros(self.model.nv)
        self._force = np.zeros(self.model.nv)

    def apply(
        self,
        data: mujoco.MjData,
        q_ref: np.ndarray,
        qd_ref: np.ndarray | None = None,
        qdd_ref: np.ndarray | None = None,
    ) -> np.ndarray:
        """Write the arm torques into ``data.ctrl`` and return the joint error [rad]."""
        dof = self.arm.dof
        err = q_ref - data.qpos[self.arm.qpos]
        derr = (0.0 if qd_ref is None else qd_ref) - data.qvel[dof]
        tau = data.qfrc_bias[dof] + self._kp * err + self._kd * derr
        if qdd_ref is not None:
            self._acc[:] = 0.0
            self._acc[dof] = qdd_ref
            mujoco.mj_mulM(self.model, data, self._force, self._acc)
            tau += self._force[dof]
        data.ctrl[self.arm.arm_act] = np.clip(tau, -self.arm.torque_limit, self.arm.torque_limit)
        return err

    def hold(self, data: mujoco.MjData, q_ref: np.ndarray) -> np.ndarray:
        """Regulate to a fixed posture."""
        return self.apply(data, q_ref)


def set_hand(data: mujoco.MjData, arm: ArmIndex, spread: float, fingers) -> None:
    """Command the hand's servos: spread angle and the three proximal flexion angles [rad]."""
    f = np.broadcast_to(np.asarray(fingers, dtype=float), (3,))
    data.ctrl[arm.hand_act] = (spread, *f)
