"""Error classes of aros-sim: every error the package raises derives from :class:`ArosError`."""

from __future__ import annotations


class ArosError(Exception):
    """Base class of every aros-sim error."""


class ModelError(ArosError):
    """A model, asset or name lookup problem (unknown joint, site, camera...)."""


class ScenarioError(ArosError):
    """An invalid scenario: a bad field, an unknown key, an impossible value."""


class RenderError(ArosError):
    """Off-screen rendering is unavailable or was asked for something invalid."""


class EnvError(ArosError):
    """A Gymnasium environment was built or driven with an invalid value (bad action, option)."""
