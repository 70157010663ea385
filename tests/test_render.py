"""Off-screen rendering: backend selection, cameras and sizes, frames, panels and video."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aros_sim import render
from aros_sim.errors import ArosError, RenderError

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from render_scene import SCENE_XML  # noqa: E402

SMALL = (160, 120)


@pytest.fixture(scope="module")
def gl() -> str:
    try:
        return render.ensure_gl_backend()
    except RenderError as err:  # a machine without any off-screen OpenGL
        pytest.skip(str(err))


@pytest.fixture(scope="module")
def model(gl: str):
    import mujoco

    return mujoco.MjModel.from_xml_string(SCENE_XML)


def _run_python(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, "PYTHONPATH": str(REPO), **env},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def _trajectory(model, duration: float = 1.0, n: int = 101) -> tuple[np.ndarray, np.ndarray]:
    """The box slides along x and the arm swings."""
    time = np.linspace(0.0, duration, n)
    qpos = np.tile(model.qpos0, (n, 1))
    s = time / duration
    qpos[:, 0] = -0.3 + 0.6 * s  # box x [m]
    qpos[:, 7] = -1.2 + 2.4 * s  # shoulder [rad]
    qpos[:, 8] = 1.0 * np.sin(np.pi * s)  # elbow [rad]
    return time, qpos


# ----------------------------------------------------------------------------- backend


_CHECK_BACKEND = """
import aros_sim.render, aros_sim.panels, aros_sim.video, aros_sim.plots  # must not crash
from aros_sim.errors import RenderError
try:
    aros_sim.render.ensure_gl_backend()
except RenderError as err:
    print(err)
    raise SystemExit(3)
"""


@pytest.mark.parametrize("value", ["bogus", "osmesa-typo"])
def test_bad_mujoco_gl_gives_one_clear_error(value: str) -> None:
    proc = _run_python(_CHECK_BACKEND, MUJOCO_GL=value)
    assert proc.returncode == 3, proc.stderr
    assert f"MUJOCO_GL='{value}' does not work here" in proc.stdout
    assert "Install" in proc.stdout and "--no-render" in proc.stdout
    assert "Traceback" not in proc.stderr


def test_a_missing_backend_library_gives_the_clear_error_too() -> None:
    # With MUJOCO_GL=osmesa and no libOSMesa, importing mujoco's GL layer itself fails inside
    # PyOpenGL; the probe runs it in a subprocess, so here it is one RenderError.
    if render.probe_gl_backend("osmesa")[0]:
        pytest.skip("OSMesa is installed here")
    proc = _run_python(_CHECK_BACKEND, MUJOCO_GL="osmesa")
    assert proc.returncode == 3, proc.stderr
    assert "MUJOCO_GL='osmesa' does not work here" in proc.stdout and "libosmesa6" in proc.stdout


def test_disabled_mujoco_gl_is_an_error_only_when_rendering_is_required() -> None:
    proc = _run_python(_CHECK_BACKEND, MUJOCO_GL="disable")
    assert proc.returncode == 3 and "disables rendering" in proc.stdout
    proc = _run_python(
        "from aros_sim.render import ensure_gl_backend; print(ensure_gl_backend(required=False))",
        MUJOCO_GL="disable",
    )
    assert proc.returncode == 0 and proc.stdout.strip() == "disable"


def test_backend_is_chosen_and_exported(gl: str) -> None:
    assert os.environ["MUJOCO_GL"] == gl
    assert render.probe_gl_backend(gl)[0]
    assert render.ensure_gl_backend() == gl  # idempotent: the exported value is kept


def test_render_error_is_an_aros_error() -> None:
    assert issubclass(RenderError, ArosError)


# ----------------------------------------------------------------------------- cameras, sizes


def test_unknown_camera_lists_the_cameras(model) -> None:
    with pytest.raises(RenderError, match=r"camera 'nope' does not exist.*'front', 'top'"):
        render.SceneRenderer(model, "nope", SMALL)
    assert render.resolve_camera(model, "top") == 1


@pytest.mark.parametrize("size", [(0, 10), (10, -1), (10_000, 10), ("a", 3), (1,)])
def test_bad_sizes_are_rejected(size) -> None:
    with pytest.raises(RenderError, match="size"):
        render.validate_size(size)


def test_parse_size_and_even_check() -> None:
    assert render.parse_size("1280x720") == (1280, 720)
    assert render.parse_size(" 64 X 48 ") == (64, 48)
    with pytest.raises(RenderError, match="WIDTHxHEIGHT"):
        render.parse_size("1280*720")
    with pytest.raises(RenderError, match="even"):
        render.validate_size((161, 120), even=True)


def test_size_above_the_offscreen_buffer_is_rendered_and_the_model_restored(model) -> None:
    offwidth, offheight = model.vis.global_.offwidth, model.vis.global_.offheight
    image = render.render_still(model, camera="front", size=(offwidth + 64, 64), preset="fast")
    assert image.shape == (64, offwidth + 64, 3)
    assert (model.vis.global_.offwidth, model.vis.global_.offheight) == (offwidth, offheight)
    assert model.vis.quality.numslices == 28 and model.vis.quality.offsamples == 4  # defaults


def test_unknown_preset_lists_presets() -> None:
    with pytest.raises(RenderError, match="stills, fast"):
        render.get_preset("ultra")


# ----------------------------------------------------------------------------- frames


def test_frames_have_shape_dtype_and_content(model) -> None:
    with render.SceneRenderer(model, "front", SMALL, "fast") as renderer:
        image = renderer.render_qpos(model.qpos0)
        top = renderer.render_qpos(model.qpos0, camera="top")
    assert image.shape == (SMALL[1], SMALL[0], 3) and image.dtype == np.uint8
    assert image.std() > 10.0  # not blank: a textured floor, a table, an arm
    assert np.abs(image.astype(int) - top).mean() > 10.0  # another camera, another picture


def test_presets_differ(model) -> None:
    fast = render.render_still(model, camera="front", size=SMALL, preset="fast")
    stills = render.render_still(model, camera="front", size=SMALL, preset="stills")
    # Shadows and reflections darken and brighten parts of the floor.
    assert np.abs(fast.astype(int) - stills).mean() > 1.0


def test_renderer_is_reused_and_closed(model) -> None:
    time, qpos = _trajectory(model)
    renderer = render.SceneRenderer(model, "front", SMALL)
    first = renderer.render_qpos(qpos[0])
    last = renderer.render_qpos(qpos[-1])
    assert np.abs(first.astype(int) - last).mean() > 1.0  # the pose shows
    renderer.close()
    renderer.close()  # twice is fine
    with pytest.raises(RenderError, match="after close"):
        renderer.render_qpos(qpos[0])


# ----------------------------------------------------------------------------- timeline


def test_qpos_trajectory_interpolates_and_clamps(model) -> None:
    time, qpos = _trajectory(model)
    q = render.QposTrajectory(model, time, qpos)
    np.testing.assert_allclose(q(time[10]), qpos[10], atol=1e-12)
    mid = 0.5 * (time[10] + time[11])
    np.testing.assert_allclose(q(mid)[7], 0.5 * (qpos[10, 7] + qpos[11, 7]), atol=1e-12)
    np.testing.assert_allclose(q(-5.0), qpos[0])
    np.testing.assert_allclose(q(99.0), qpos[-1])


def test_quaternions_are_interpolated_on_the_shorter_arc(model) -> None:
    time = np.array([0.0, 1.0])
    qpos = np.tile(model.qpos0, (2, 1))
    half = np.pi / 4  # 90 deg about z, then the same rotation written as -q
    qpos[0, 3:7] = [1, 0, 0, 0]
    qpos[1, 3:7] = [-np.cos(half), 0, 0, -np.sin(half)]
    quat = render.QposTrajectory(model, time, qpos)(0.5)[3:7]
    assert np.linalg.norm(quat) == pytest.approx(1.0, abs=1e-12)
    # Halfway is 45 deg about z: (cos 22.5, 0, 0, sin 22.5), not a flip through 180 deg.
    np.testing.assert_allclose(quat, [np.cos(np.pi / 8), 0, 0, np.sin(np.pi / 8)], atol=1e-12)


def test_mocap_bodies_follow_the_record(model) -> None:
    time = np.array([0.0, 1.0])
    qpos = np.tile(model.qpos0, (2, 1))
    mocap_pos = np.array([[[-0.3, 0.3, 0.5]], [[0.3, 0.3, 0.9]]])
    mocap_quat = np.array([[[1.0, 0, 0, 0]], [[0, 0, 0, 1.0]]])
    trajectory = render.QposTrajectory(model, time, qpos, mocap_pos, mocap_quat)
    pos, quat = trajectory.mocap(0.5)
    np.testing.assert_allclose(pos, [[0.0, 0.3, 0.7]], atol=1e-12)
    np.testing.assert_allclose(quat, [[np.sqrt(0.5), 0, 0, np.sqrt(0.5)]], atol=1e-12)
    with render.SceneRenderer(model, "front", SMALL) as renderer:
        start, end = renderer.render_at(trajectory, 0.0), renderer.render_at(trajectory, 1.0)
        np.testing.assert_allclose(renderer.data.mocap_pos, mocap_pos[1])
    assert np.abs(start.astype(int) - end).mean() > 0.3  # only the sphere moved
    with pytest.raises(RenderError, match="nmocap"):
        render.QposTrajectory(model, time, qpos, mocap_pos[:, :, :2])


def test_qpos_shape_is_checked(model) -> None:
    with pytest.raises(RenderError, match="nq"):
        render.QposTrajectory(model, np.zeros(3), np.zeros((3, model.nq + 1)))


def test_frame_times_and_active_segment() -> None:
    assert len(render.frame_times(0.0, 2.0, 30)) == 60
    assert len(render.frame_times(1.0, 2.23, 30)) == 37
    np.testing.assert_allclose(np.diff(render.frame_times(0.0, 1.0, 30)), 1 / 30)
    segments = render.as_segments([(0.0, 1.0, "reach"), (1.0, 2.0, "transport")])
    assert render.active_segment(segments, 0.5).label == "reach"
    assert render.active_segment(segments, 1.0).label == "transport"
    assert render.active_segment(segments, 3.0) is None
    with pytest.raises(RenderError, match="ends before it starts"):
        render.as_segments([(2.0, 1.0, "backwards")])


# ----------------------------------------------------------------------------- panels


def test_panel_sheet(model, tmp_path: Path) -> None:
    from aros_sim.panels import render_panels

    time, qpos = _trajectory(model)
    captions = ["request", "grasp wheel", "transport wheel", "insert wheel"]
    panels = [(t, chr(ord("A") + k), captions[k % 4]) for k, t in enumerate(np.linspace(0, 1, 12))]
    sheet = render_panels(model, time, qpos, panels, tmp_path, size=SMALL, preset="fast")
    assert sheet.sheet_path == tmp_path / "panels.png" and sheet.sheet_path.is_file()
    assert [p.name for p in sheet.panel_paths] == [f"panel_{chr(65 + k)}.png" for k in range(12)]
    assert all(p.is_file() for p in sheet.panel_paths)
    # 4 columns x 3 rows of panels with gaps between them.
    h, w = SMALL[1], SMALL[0]
    assert sheet.sheet.shape[0] > 3 * h and sheet.sheet.shape[1] > 4 * w
    assert sheet.sheet.shape[0] < 4 * h and sheet.sheet.shape[1] < 5 * w
    for img in sheet.panels:
        assert img.shape == (h, w, 3) and img.dtype == np.uint8 and img.std() > 10.0
    for a, b in zip(sheet.panels, sheet.panels[1:], strict=False):
        assert np.abs(a.astype(int) - b).mean() > 0.5  # each panel shows another moment
    import cv2

    on_disk = cv2.imread(str(sheet.panel_paths[0]))
    assert on_disk.shape == (h, w, 3)


def test_panel_label_is_drawn(model) -> None:
    from aros_sim.panels import label_panel, panel_label

    panel = render.Panel(0.0, "B", "grasp wheel")
    assert panel_label(panel) == "B grasp wheel"
    assert panel_label(render.Panel(0.0, "B", "B grasp wheel")) == "B grasp wheel"
    image = render.render_still(model, camera="front", size=SMALL, preset="fast")
    labelled = label_panel(image, panel)
    corner = (slice(0, SMALL[1] // 4), slice(0, SMALL[0] // 2))
    assert np.abs(labelled[corner].astype(int) - image[corner]).mean() > 5.0
    assert np.array_equal(labelled[-10:, -10:], image[-10:, -10:])  # nothing elsewhere


def test_unknown_camera_in_panels_and_video(model, tmp_path: Path) -> None:
    from aros_sim.panels import render_panels
    from aros_sim.video import render_video

    time, qpos = _trajectory(model)
    with pytest.raises(RenderError, match="Available: 'front', 'top'"):
        render_panels(model, time, qpos, [(0.0, "A", "request")], tmp_path, camera="side")
    with pytest.raises(RenderError, match="Available: 'front', 'top'"):
        render_video(model, time, qpos, tmp_path / "v.mp4", camera="side", progress=False)


# ----------------------------------------------------------------------------- video


@pytest.mark.parametrize("duration", [1.0, 1.27])
def test_video_frame_count_is_duration_times_fps(model, tmp_path: Path, duration: float) -> None:
    import imageio_ffmpeg

    from aros_sim.video import render_video

    time, qpos = _trajectory(model, duration)
    info = render_video(
        model,
        time,
        qpos,
        tmp_path / "run" / "video.mp4",
        segments=[(0.0, 0.5, "reach-to-grasp wheel"), (0.5, duration, "transport wheel")],
        panels=[(0.5, "B", "grasp wheel")],
        size=SMALL,
        fps=30,
        progress=False,
    )
    n_frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(info.path))
    assert abs(n_frames - duration * 30) <= 1
    assert n_frames == info.n_frames
    assert seconds == pytest.approx(duration, abs=1.5 / 30)
    reader = imageio_ffmpeg.read_frames(str(info.path))
    meta = next(reader)
    assert tuple(meta["size"]) == SMALL and meta["fps"] == pytest.approx(30)
    frames = [np.frombuffer(f, np.uint8).reshape(SMALL[1], SMALL[0], 3) for f in reader]
    assert len(frames) == n_frames
    assert frames[0].std() > 10.0
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 1.0


def test_video_overlay_draws_text_and_timeline(model) -> None:
    from aros_sim.video import draw_overlay

    image = render.render_still(model, camera="front", size=(320, 240), preset="fast")
    segments = render.as_segments([(0.0, 1.0, "reach"), (1.0, 2.0, "transport")])
    drawn = draw_overlay(image.copy(), 0.5, segments, 0.0, 2.0, panel_times=[1.5])
    assert np.abs(drawn[:30, :100].astype(int) - image[:30, :100]).mean() > 5.0  # movement
    assert np.abs(drawn[:30, -100:].astype(int) - image[:30, -100:]).mean() > 5.0  # time
    assert not np.array_equal(drawn[-2:], image[-2:])  # timeline
    bar = max(3, 240 // 120)  # as in video._draw_timeline
    tick_row = drawn[240 - 2 * bar]
    assert (tick_row[239:241] == (255, 200, 60)).all()  # the panel at 1.5 s of 2 s: x = 240


def test_odd_video_size_is_rejected(model, tmp_path: Path) -> None:
    from aros_sim.video import render_video

    time, qpos = _trajectory(model)
    with pytest.raises(RenderError, match="even"):
        render_video(model, time, qpos, tmp_path / "v.mp4", size=(161, 120), progress=False)


def test_unwritable_output_is_a_render_error(model, tmp_path: Path) -> None:
    from aros_sim.panels import render_panels

    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    time, qpos = _trajectory(model)
    with pytest.raises(RenderError, match="cannot create the output folder"):
        render_panels(model, time, qpos, [(0.0, "A", "request")], blocker / "out", size=SMALL)


def test_video_parts_render_the_same_frames(model) -> None:
    # Split into parts (one per worker process), a video's frames are rendered from the same
    # poses with the same settings: bit-identical RGB before encoding.
    from aros_sim.video import _Part, _pose_frames, part_frames

    time, qpos = _trajectory(model)
    trajectory = render.QposTrajectory(model, time, qpos)
    times = render.frame_times(0.0, 1.0, 30)
    poses = _pose_frames(trajectory, times)
    overlay = (render.as_segments([(0.0, 1.0, "reach")]), 0.0, 1.0, [0.5])

    def frames(rows: slice) -> list[np.ndarray]:
        part = _Part(model, times[rows], poses[0][rows], None, None, "", "front", SMALL, 30.0,
                     "fast", 20, overlay)
        with render.SceneRenderer(model, "front", SMALL, "fast") as r:
            return [f.copy() for f in part_frames(part, r)]

    whole = frames(slice(None))
    split = frames(slice(0, 13)) + frames(slice(13, None))
    assert len(whole) == len(split) == len(times)
    assert all(np.array_equal(a, b) for a, b in zip(whole, split, strict=True))
    assert not np.array_equal(whole[0], whole[-1])  # the poses do differ


def test_video_in_two_processes_has_every_frame(model, tmp_path: Path, monkeypatch) -> None:
    """Two processes, their parts joined, written to a path relative to the working folder
    (``aros demo`` writes ``out/<name>/``: a relative listing of the parts broke the join)."""
    import imageio_ffmpeg

    from aros_sim.video import MIN_FRAMES_PER_WORKER, render_video

    duration = 2 * MIN_FRAMES_PER_WORKER / 30 + 0.2
    time, qpos = _trajectory(model, duration)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    info = render_video(model, time, qpos, Path("out") / "video.mp4", size=SMALL, fps=30,
                        progress=False, workers=2)
    assert info.workers == 2
    n_frames, _ = imageio_ffmpeg.count_frames_and_secs(str(info.path))
    assert n_frames == info.n_frames == round(duration * 30)
    assert set(info.timings) == {"render", "encode"}
    assert not list(tmp_path.rglob(".video-parts-*"))  # the parts are removed


# ----------------------------------------------------------------------------- fixed layer


def test_fixed_layer_gives_the_frames_of_a_full_render(model) -> None:
    # The fast preset draws the floor, the table and the post once and, per frame, the box,
    # the arm and the mocap sphere over them: the same pixels as drawing everything each frame.
    from dataclasses import replace

    time, qpos = _trajectory(model, n=21)
    mocap = np.array([[[-0.3 + 0.03 * k, 0.3, 0.5]] for k in range(len(time))])
    full = replace(render.FAST, static_background=False)
    with render.SceneRenderer(model, "front", SMALL, "fast") as layered, \
            render.SceneRenderer(model, "front", SMALL, full) as plain:
        assert layered.draws_fixed_layer_once and not plain.draws_fixed_layer_once
        for r in (layered, plain):  # a context's first frame may differ by a shade
            r.render_qpos(qpos[0])
        for q, pos in zip(qpos, mocap, strict=True):
            a, b = layered.render_qpos(q, mocap_pos=pos), plain.render_qpos(q, mocap_pos=pos)
            assert np.array_equal(a, b)
        assert np.array_equal(layered.render_qpos(qpos[5], camera="top"),
                              plain.render_qpos(qpos[5], camera="top"))
        assert not np.array_equal(a, layered.render_qpos(qpos[0]))  # the poses do show


def test_fixed_layer_is_left_out_where_it_would_change_the_image(model) -> None:
    import copy

    import mujoco

    def layered(m, preset="fast") -> bool:
        with render.SceneRenderer(m, "front", SMALL, preset) as r:
            return r.draws_fixed_layer_once

    assert layered(model) and not layered(model, "stills")  # shadows of what moves
    see_through = copy.copy(model)
    see_through.geom_rgba[-1, 3] = 0.5
    assert not layered(see_through)
    tracking = copy.copy(model)
    tracking.cam_mode[0] = mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    assert not layered(tracking)
    moving_light = copy.copy(model)
    moving_light.light_mode[0] = mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODY
    assert not layered(moving_light)
