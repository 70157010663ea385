"""Planned movements of any MuJoCo arm, run in physics with the arm's own actuators.

:class:`ArmRun` drives the arm joints of an :class:`~planners.ArmDescription` through the
phases of a :class:`~planners.MovementPlan` with :class:`~aros_sim.control.ArmController`
(torque motors or position actuators, whichever the model has), commands the hand joints'
position actuators to the phases' hand values, and records every step: time, ``qpos``,
``qvel``, ``ctrl``, the tracking error and the palm position, and every contact between
the arm and anything else (the arm's self-contacts and the contacts a caller allows, e.g.
the fingers on a grasped object, are not counted).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from aros_sim.control import ArmController, JointDrive, kinds
from aros_sim.errors import ModelError
from planners.description import ArmDescription
from planners.obstacles import subtree_bodies
from planners.plan import Phase


@dataclass(frozen=True)
class Contact:
    """A contact between the arm and something else."""

    time: float
    arm_geom: str
    other_geom: str
    dist: float

    def to_dict(self) -> dict:
        return {"time": self.time, "arm_geom": self.arm_geom, "other_geom": self.other_geom,
                "dist": self.dist}


@dataclass
class Record:
    """What a run recorded, one row per physics step."""

    time: list[float] = field(default_factory=list)
    qpos: list[np.ndarray] = field(default_factory=list)
    qvel: list[np.ndarray] = field(default_factory=list)
    ctrl: list[np.ndarray] = field(default_factory=list)
    tracking_error: list[float] = field(default_factory=list)
    palm: list[np.ndarray] = field(default_factory=list)
    contacts: list[Contact] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows as arrays, with the keys of ``aros run``'s ``trajectory.npz`` (``palm``:
        ``(n, 1, 3)``, one arm)."""
        return {"time": np.array(self.time), "qpos": np.array(self.qpos),
                "qvel": np.array(self.qvel), "ctrl": np.array(self.ctrl),
                "tracking_error": np.array(self.tracking_error),
                "palm": np.array(self.palm)[:, None, :]}


class ArmRun:
    """Runs plans of one arm in ``data`` (see the module docstring).

    Args:
        model: The model (the arm and its scene).
        data: Its state; the run steps it.
        arm: The planner's description of the arm.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, arm: ArmDescription) -> None:
        self.model, self.data, self.arm = model, data, arm
        self.drive = JointDrive.from_joints(model, arm.arm_joints)
        self.control = ArmController(model, self.drive)
        hand = JointDrive.from_joints(model, arm.hand_joints) if arm.hand_joints else None
        self.hand_act = np.zeros(0, dtype=int) if hand is None else hand.arm_act
        if len(self.hand_act) and set(kinds(model, self.hand_act).tolist()) != {"position"}:
            raise ModelError(f"arm {arm.name!r}: the hand joints need position actuators")
        root = int(model.jnt_bodyid[model.joint(arm.arm_joints[0]).id])
        self.arm_bodies = subtree_bodies(model, root)
        self.palm_site = model.site(arm.palm_site).id
        self.record = Record()
        self.hand_cmd = data.ctrl[self.hand_act].copy()
        self._n_arm = len(arm.arm_joints)

    def run(self, phases: Sequence[Phase], allowed: Iterable[int] = (),
            keep_hand: bool = False, settle_s: float = 0.0) -> float:
        """Track ``phases`` one after the other, then hold the last posture ``settle_s``
        seconds; returns the largest tracking error [rad]. Contacts of the arm with bodies
        in ``allowed`` are not recorded; ``keep_hand``: the hand keeps its last command."""
        worst = 0.0
        allowed = set(allowed)
        dt = self.model.opt.timestep
        for ph in phases:
            t = np.arange(1, int(round(ph.T / dt)) + 1) * dt
            s = ph.sample(t)
            for q, qd, qdd in zip(s.q, s.qd, s.qdd, strict=True):
                if not keep_hand and len(self.hand_act):
                    self.hand_cmd = q[self._n_arm:]
                worst = max(worst, self.step(q[:self._n_arm], qd[:self._n_arm],
                                             qdd[:self._n_arm], allowed))
            last = s.q[-1, :self._n_arm]
        if phases and settle_s > 0:
            for _ in range(int(round(settle_s / dt))):
                self.step(last, None, None, allowed)
        return worst

    def hold(self, q: np.ndarray, seconds: float, allowed: Iterable[int] = ()) -> None:
        """Hold the arm at ``q`` (the hand at its command) for ``seconds``."""
        for _ in range(int(round(seconds / self.model.opt.timestep))):
            self.step(q, None, None, set(allowed))

    def step(self, q: np.ndarray, qd: np.ndarray | None, qdd: np.ndarray | None,
             allowed: set[int]) -> float:
        """One physics step towards reference ``q``; returns the tracking error [rad]."""
        d = self.data
        err = float(np.abs(self.control.apply(d, q, qd, qdd)).max())
        d.ctrl[self.hand_act] = self.hand_cmd
        mujoco.mj_step(self.model, d)
        rec = self.record
        rec.time.append(float(d.time))
        rec.qpos.append(d.qpos.copy())
        rec.qvel.append(d.qvel.copy())
        rec.ctrl.append(d.ctrl.copy())
        rec.tracking_error.append(err)
        rec.palm.append(d.site_xpos[self.palm_site].copy())
        self._contacts(allowed)
        return err

    def _contacts(self, allowed: set[int]) -> None:
        m, d = self.model, self.data
        for c in d.contact[:d.ncon]:
            b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
            in1, in2 = b1 in self.arm_bodies, b2 in self.arm_bodies
            if in1 == in2 or (b2 if in1 else b1) in allowed or c.dist > 0:
                continue
            g_arm, g_other = (c.geom1, c.geom2) if in1 else (c.geom2, c.geom1)
            self.record.contacts.append(Contact(
                float(d.time), m.geom(g_arm).name or f"geom{g_arm}",
                m.geom(g_other).name or f"geom{g_other}", float(c.dist)))
