"""Drawing an environment's scene: an off-screen renderer or a passive viewer, made once."""

from __future__ import annotations

import mujoco
import numpy as np


def warn_no_render_mode() -> None:
    """What an environment's ``render()`` says when it was made without a render mode."""
    import gymnasium

    gymnasium.logger.warn(
        "render() called without a render_mode; make the env with "
        "render_mode='rgb_array' or 'human'"
    )


class EnvDisplay:
    """Renders ``rgb_array`` frames (fast preset) or syncs a ``human`` viewer; reuses both."""

    def __init__(self, mode: str, camera: str, size: tuple[int, int]) -> None:
        self.mode, self.camera, self.size = mode, camera, size
        self._renderer = None
        self._viewer = None

    def show(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray | None:
        if self.mode == "rgb_array":
            if self._renderer is None:
                from aros_sim.render import SceneRenderer

                self._renderer = SceneRenderer(model, self.camera, self.size, "fast")
            return self._renderer.render(data)
        if self._viewer is None:
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(model, data)
        self._viewer.sync()
        return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
