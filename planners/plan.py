"""What a movement plan is: phases of Eq. (1), finger closure, statistics, verification."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planners.closure import GraspClosure
from planners.nlp import SubproblemStats
from planners.targets import PalmTarget
from planners.trajectory import Eq1Trajectory, JointSamples


@dataclass(frozen=True)
class Phase:
    """One sub-movement: Eq. (1) over the planner variables ``[arm, hand variables]``.

    Attributes:
        name: ``"request"``, ``"reach"``, ``"approach"``, ``"insert"`` or ``"home"`` (or a
            caller's, see :meth:`~planners.planner.ArmPlanner.phase`).
        variables: Names of the planner variables (arm joint names, then the hand's, e.g.
            ``"spread"``, ``"finger"``).
        joints: The model joints the phase drives (arm joints, then hand joints).
        trajectory: Eq. (1) over the variables (theta0, thetaf, thetab or None, v0, a0, T, tb).
        hand_a, hand_b: Coupling, ``q_hand = hand_a @ hand variables + hand_b``.
    """

    name: str
    variables: tuple[str, ...]
    joints: tuple[str, ...]
    trajectory: Eq1Trajectory
    hand_a: np.ndarray
    hand_b: np.ndarray

    @property
    def T(self) -> float:
        """Duration [s]."""
        return self.trajectory.T

    @property
    def theta0(self) -> np.ndarray:
        return self.trajectory.theta0

    @property
    def thetaf(self) -> np.ndarray:
        return self.trajectory.thetaf

    @property
    def thetab(self) -> np.ndarray | None:
        return self.trajectory.thetab

    def sample(self, t: Any) -> JointSamples:
        """Model joint positions [rad], velocities and accelerations at times ``t`` [s],
        columns in the order of :attr:`joints`, with the finger coupling applied."""
        s = self.trajectory.sample(t)
        n = len(self.variables) - self.hand_a.shape[1]
        out = []
        for v, with_b in ((s.q, True), (s.qd, False), (s.qdd, False)):
            hand = v[:, n:] @ self.hand_a.T + (self.hand_b if with_b else 0.0)
            out.append(np.hstack([v[:, :n], hand]))
        return JointSamples(*out)

    def with_duration(self, T: float) -> Phase:
        """The same phase executed in ``T`` seconds."""
        return Phase(self.name, self.variables, self.joints, self.trajectory.with_duration(T),
                     self.hand_a, self.hand_b)


@dataclass(frozen=True)
class Verification:
    """Independent check of a plan with MuJoCo's own geom distances.

    Attributes:
        min_clearance: Smallest signed distance between the robot's (and held object's)
            collision geoms and the scene's, over all samples [m] (capped at the query
            range, 0.05 m, when nothing is near), intended contacts excluded.
        where: ``(phase, t [s], geom, geom)`` of that minimum.
        target_clearance: Smallest distance to the grasp target before the intended contact
            window at the end of a reach [m] (None without a target).
        intended_clearance: Smallest distance over the intended contacts (a held object
            during the insertion), reported, not counted [m] (None if there are none).
        samples: Samples checked.
        collision_free: ``min_clearance >= margin`` (the settings' ``verify_margin``, 0 by
            default) and ``target_clearance`` at least that margin, or the final
            posture's own distance to the target if smaller.
    """

    min_clearance: float
    where: tuple[str, float, str, str]
    target_clearance: float | None
    intended_clearance: float | None
    samples: int
    collision_free: bool


@dataclass(frozen=True)
class Detour:
    """A bounce that doubling Pb's samples made much larger: the sparser answer passed
    ``geom`` between its samples, ``shortfall`` [m] short of the margin; its Pb objective
    ``sparse_obj``, the denser one's ``dense_obj``."""

    geom: str
    shortfall: float
    sparse_obj: float
    dense_obj: float


@dataclass(frozen=True)
class MovementPlan:
    """The answer to a movement request (check ``success`` first).

    Attributes:
        kind: ``"reach"``, ``"request"``, ``"reach_to_grasp"``, ``"transport"`` or
            ``"return_home"``.
        success: All subproblems converged (and, when verified, the plan is collision-free).
        phases: The sub-movements, executed one after the other.
        stats: Per-subproblem statistics (Tables 2 and 3 of the paper).
        closure: Finger closure on the object, for grasps.
        grip_angle: Finger variable that closes the hand on the object [rad] (the largest
            of the per-finger angles), for grasps.
        verification: The MuJoCo check, if run.
        message: Why it failed, when it did.
        extras: Free-form annotations a caller may attach (the planner leaves it empty).
        palm_targets: The targets of the final-posture problems solved (Pa, or Pa1, Pa2).
        detour: Set where more samples of Pb turned a bounce that grazed an obstacle
            between its samples into a much larger one (the planner then tries the sparser
            samples with that obstacle grown, :data:`~planners.planner.DETOUR_RATIO`).
        unused_cpu_s: CPU seconds of solves that ran for the plan but whose answers it did
            not keep (a Pb solved again with more samples, where the first answer stands).
    """

    kind: str
    success: bool
    phases: tuple[Phase, ...] = ()
    stats: tuple[SubproblemStats, ...] = ()
    closure: GraspClosure | None = None
    grip_angle: float | None = None
    verification: Verification | None = None
    message: str = ""
    extras: dict = field(default_factory=dict)
    palm_targets: tuple[PalmTarget, ...] = ()
    detour: Detour | None = None
    unused_cpu_s: float = 0.0

    @property
    def cpu_s(self) -> float:
        """CPU seconds of every solve the plan took, those it did not keep included."""
        return float(sum(st.cpu_s for st in self.stats)) + self.unused_cpu_s

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(sum(p.T for p in self.phases))
