"""Planner error hierarchy.

Every error the planner raises on bad input derives from :class:`PlannerError`. Solver
failures (unreachable target, non-converged solve) are *not* errors: they come back as
results with ``success=False``.
"""

from __future__ import annotations

from collections.abc import Iterable


class PlannerError(Exception):
    """Base class of every error raised by :mod:`planners`."""


class UnknownNameError(PlannerError, KeyError):
    """A joint, site, body, geom, object or arm name that the model does not have."""

    def __init__(self, kind: str, name: str, available: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.available = sorted(available)
        shown = ", ".join(self.available[:40])
        more = "" if len(self.available) <= 40 else f", ... ({len(self.available)} in all)"
        super().__init__(f"{kind} {name!r} does not exist. Available: {shown}{more}")

    def __str__(self) -> str:  # KeyError would otherwise repr() the message
        return self.args[0]


class InvalidInputError(PlannerError, ValueError):
    """A numeric input that is NaN, of the wrong shape or outside its allowed range."""
