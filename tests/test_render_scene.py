"""The shipped scene renders: its cameras exist and show something, at the sizes the CLI uses."""

from __future__ import annotations

import numpy as np
import pytest

from aros_sim import render
from aros_sim.errors import RenderError

CAMERAS = ("front", "top", "head_left", "head_right")


@pytest.fixture(scope="module")
def gl() -> str:
    try:
        return render.ensure_gl_backend()
    except RenderError as err:
        pytest.skip(str(err))


def test_scene_has_the_cameras_and_a_full_hd_buffer(scene_model) -> None:
    names = render.camera_names(scene_model)
    assert set(CAMERAS) <= set(names), names
    assert scene_model.vis.global_.offwidth >= 1920 and scene_model.vis.global_.offheight >= 1080


def test_every_camera_shows_the_scene(gl: str, scene_model) -> None:
    qpos = scene_model.key_qpos[0] if scene_model.nkey else scene_model.qpos0
    images = {}
    with render.SceneRenderer(scene_model, "front", (192, 108), "fast") as renderer:
        for camera in CAMERAS:
            images[camera] = renderer.render_qpos(qpos, camera=camera)
    for camera, image in images.items():
        assert image.shape == (108, 192, 3) and image.dtype == np.uint8
        assert image.std() > 10.0, f"camera {camera!r} shows a blank image"
    assert np.abs(images["front"].astype(int) - images["top"]).mean() > 10.0


def test_unknown_camera_lists_the_scene_cameras(gl: str, scene_model) -> None:
    with pytest.raises(RenderError, match="Available: .*'front'.*'head_left'"):
        render.SceneRenderer(scene_model, "behind", (64, 48))
