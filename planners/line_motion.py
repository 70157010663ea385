"""A straight, bell-shaped hand movement: the palm along a line on a minimum-jerk time law.

Flash and Hogan's model of a point-to-point hand movement is a straight hand path travelled
with a minimum-jerk speed profile (one bell-shaped peak). An insertion (a wheel slid onto
its axle, a column lowered into its socket) needs exactly that: the hand on the insertion
line all the way, in one smooth movement. A joint-space Eq. (1) movement between the two
end postures bows the hand off the line, so here the joint posture is solved along it:

- the line from the start target to the end target is cut into ``knots`` equal pieces and a
  final-posture problem (Pa) is solved at every cut, each warm-started from the previous
  answer (a chain, so the arm stays on one redundancy branch);
- the postures are joined by a natural cubic spline ``q(u)`` in the path parameter
  ``u`` in [0, 1] (the knots are equally spaced along the line, so the palm's distance along
  it is nearly proportional to ``u``);
- time enters through ``u(t) = 10 s^3 - 15 s^4 + 6 s^5``, ``s = t / T``: the movement starts
  and ends at rest and its speed has one peak.

Velocities and accelerations follow by the chain rule: ``qd = q'(u) u'``, ``qdd = q''(u) u'^2
+ q'(u) u''``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from planners.targets import PalmTarget
from planners.trajectory import JointSamples

if TYPE_CHECKING:  # the planner imports nothing from here; avoid the cycle at run time
    from planners.nlp import SubproblemStats
    from planners.plan import Phase
    from planners.planner import ArmPlanner

#: Pieces the line is cut into: enough that the hand stays within a fraction of a millimetre
#: of the line between two solved postures on a 15 cm insertion.
KNOTS = 8


def _natural_spline(y: np.ndarray) -> np.ndarray:
    """Second derivatives at the knots of the natural cubic spline through the rows of ``y``
    at equally spaced ``u`` in [0, 1] (zero at both ends)."""
    n = len(y) - 1
    h = 1.0 / n
    m = np.zeros_like(y)
    if n < 2:
        return m
    a = np.zeros((n - 1, n - 1))
    np.fill_diagonal(a, 4.0)
    idx = np.arange(n - 2)
    a[idx, idx + 1] = a[idx + 1, idx] = 1.0
    rhs = 6.0 / h**2 * (y[2:] - 2.0 * y[1:-1] + y[:-2])
    m[1:-1] = np.linalg.solve(a, rhs)
    return m


@dataclass(frozen=True)
class LineTrajectory:
    """Joint postures solved along a palm line, travelled on a minimum-jerk time law.

    Attributes:
        knots: Postures (planner variables) at equally spaced points of the line, first to
            last, shape ``(K + 1, n)`` [rad].
        T: Duration [s].
    """

    knots: np.ndarray
    T: float

    @property
    def theta0(self) -> np.ndarray:
        return self.knots[0]

    @property
    def thetaf(self) -> np.ndarray:
        return self.knots[-1]

    @property
    def thetab(self) -> None:
        """No bounce: the movement is direct."""
        return None

    def with_duration(self, T: float) -> LineTrajectory:
        return replace(self, T=float(T))

    def _spline(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        y = self.knots
        n = len(y) - 1
        h = 1.0 / n
        m = _natural_spline(y)
        k = np.clip((u / h).astype(int), 0, n - 1)
        a = (u - k * h)[:, None]  # distance from the knot on the left
        b = h - a
        y0, y1, m0, m1 = y[k], y[k + 1], m[k], m[k + 1]
        pos = (m0 * b**3 + m1 * a**3) / (6 * h) + (y0 / h - m0 * h / 6) * b \
            + (y1 / h - m1 * h / 6) * a
        vel = (-m0 * b**2 + m1 * a**2) / (2 * h) - (y0 / h - m0 * h / 6) \
            + (y1 / h - m1 * h / 6)
        acc = (m0 * b + m1 * a) / h
        return pos, vel, acc

    def sample(self, t: Any) -> JointSamples:
        """Positions [rad], velocities [rad/s] and accelerations [rad/s^2] at times ``t`` [s]."""
        s = np.clip(np.atleast_1d(np.asarray(t, dtype=float)) / self.T, 0.0, 1.0)
        u = s**3 * (10 - 15 * s + 6 * s * s)
        du = (30 * s**2 - 60 * s**3 + 30 * s**4) / self.T
        ddu = (60 * s - 180 * s**2 + 120 * s**3) / self.T**2
        q, dq, ddq = self._spline(u)
        return JointSamples(q, dq * du[:, None], ddq * du[:, None] ** 2 + dq * ddu[:, None])


def line_phase(planner: ArmPlanner, name: str, q_start: np.ndarray, start: PalmTarget,
               end: PalmTarget, obstacles=(), T: float = 1.0, knots: int = KNOTS,
               delta: float | None = None) -> tuple[Phase | None, list[SubproblemStats]]:
    """One movement of the palm along the straight line from ``start`` to ``end`` (targets
    that differ only in position), from the posture ``q_start`` (planner variables, at
    ``start``) in ``T`` seconds, the hand variables kept.

    Returns the phase (None if a posture on the line has no solution) and the statistics of
    the final-posture problems solved at the knots (named ``Pl1`` ... ``PlK``).
    """
    q_start = np.asarray(q_start, dtype=float)
    n_arm = len(planner.description.arm_joints)
    hand = q_start[n_arm:]
    chain, stats, res = [q_start], [], None
    for k in range(1, knots + 1):
        s = k / knots
        target = replace(end, position=start.position + s * (end.position - start.position))
        res = planner.final_posture(chain[-1], target, obstacles, hand=hand, name=f"Pl{k}",
                                    delta=delta, start=res)
        stats.append(res.stats)
        if not res.success:
            return None, stats
        chain.append(np.concatenate([res.x, hand]))
    base = planner.phase(name, chain[0], chain[-1], None, T)
    return replace(base, trajectory=LineTrajectory(np.array(chain), float(T))), stats
