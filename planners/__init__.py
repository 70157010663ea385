"""Robot-agnostic human-like motion planner (Eq. 1 of Costa e Silva et al., Pa/Pb NLPs, IPOPT).

Public API (more is added as the planner grows):

- :mod:`planners.trajectory`: Eq. (1) in numpy (:func:`planners.trajectory.evaluate`, vectorised
  over time, returns q, qd, qdd) and in CasADi (:func:`planners.trajectory.evaluate_casadi`).
- :mod:`planners.errors`: :class:`PlannerError` and its subclasses.

``planners`` never imports ``aros_sim``: robot names are passed in by the caller.
"""

from planners.errors import InvalidInputError, PlannerError, UnknownNameError

__all__ = ["InvalidInputError", "PlannerError", "UnknownNameError"]
