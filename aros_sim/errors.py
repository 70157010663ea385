"""Exception classes of aros-sim: every error the project raises derives from ``ArosError``."""


class ArosError(Exception):
    """Base class of all aros-sim errors."""


class RenderError(ArosError):
    """Off-screen rendering, video encoding or plotting could not produce its output."""
