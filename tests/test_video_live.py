"""The video rendered during the run (``LiveVideo``): the same frames as ``render_video``."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from aros_sim import render
from aros_sim.errors import RenderError

sys.path.insert(0, str(Path(__file__).parent))
from render_scene import SCENE_XML  # noqa: E402

SMALL = (160, 120)


@pytest.fixture(scope="module")
def model():
    try:
        render.ensure_gl_backend()
    except RenderError as err:  # a machine without any off-screen OpenGL
        pytest.skip(str(err))
    import mujoco

    return mujoco.MjModel.from_xml_string(SCENE_XML)


def _record(model, duration: float, dt: float = 0.01):
    """The box slides, the arm swings and the mocap sphere rises, sampled every ``dt``."""
    time = np.arange(0.0, duration + dt / 2, dt)
    s = time / duration
    qpos = np.tile(model.qpos0, (len(time), 1))
    qpos[:, 0] = -0.3 + 0.6 * s
    qpos[:, 7] = -1.2 + 2.4 * s
    qpos[:, 8] = np.sin(np.pi * s)
    mocap_pos = np.tile([-0.3, 0.3, 0.5], (len(time), 1, 1))
    mocap_pos[:, 0, 2] += 0.3 * s
    mocap_quat = np.tile([1.0, 0, 0, 0], (len(time), 1, 1))
    return {"time": time, "qpos": qpos, "mocap_pos": mocap_pos, "mocap_quat": mocap_quat}


def _frames(path: Path) -> list[np.ndarray]:
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    next(reader)
    return [np.frombuffer(f, np.uint8).reshape(SMALL[1], SMALL[0], 3) for f in reader]


def test_a_video_rendered_during_the_run_equals_one_rendered_after(model, tmp_path) -> None:
    from aros_sim.video import LiveVideo, render_video

    duration = 1.37  # frames 0..40 (round(41.1)); a movement ends between two frames
    rec = _record(model, duration)
    segments = [(0.0, 0.5, "reach-to-grasp wheel"), (0.5, 1.0, "transport wheel"),
                (1.0, duration, "return home")]
    panels = [(0.5, "B", "grasp wheel"), (1.0, "C", "transport wheel")]
    after = render_video(model, **rec, path=tmp_path / "after.mp4", segments=segments,
                         panels=panels, size=SMALL, fps=30, progress=False, workers=1)
    with LiveVideo(model, "front", SMALL, fps=30) as live:
        for t_end in (0.5, 0.505, 1.0):  # the record as each movement ends
            rows = rec["time"] <= t_end + 1e-9
            live.extend(**{k: v[rows] for k, v in rec.items()})
            assert live.frames_sent == int(np.floor(rec["time"][rows][-1] * 30))
        live.finish(tmp_path / "live" / "video.mp4", **rec, segments=segments, panels=panels)
        info = live.wait()
    assert info.n_frames == after.n_frames == round(duration * 30)
    assert set(info.timings) == {"render", "encode"}
    ours, theirs = _frames(info.path), _frames(after.path)
    assert len(ours) == len(theirs) == info.n_frames
    # the same RGB frames into the same (deterministic) encoder: the same decoded frames,
    # the overlay's timeline of the whole run included
    assert all(np.array_equal(a, b) for a, b in zip(ours, theirs, strict=True))
    assert not np.array_equal(ours[0][-4:], ours[-1][-4:])  # the timeline's cursor moved
    assert not list(tmp_path.rglob("frames.rgb"))


def test_a_failed_worker_is_a_render_error(model, tmp_path) -> None:
    from aros_sim.video import LiveVideo

    rec = _record(model, 0.5)
    live = LiveVideo(model, "front", SMALL, fps=30)
    live._job._proc.kill()  # the worker dies mid-run
    live._job._proc.wait()
    with pytest.raises(RenderError, match="the video's worker failed"):
        live.extend(**rec)
        live.finish(tmp_path / "v.mp4", **rec)
        live.wait()
    live.close()


def test_bad_settings_fail_before_the_worker_starts(model) -> None:
    from aros_sim.video import LiveVideo

    with pytest.raises(RenderError, match="does not exist"):
        LiveVideo(model, "nowhere", SMALL)
    with pytest.raises(RenderError, match="even"):
        LiveVideo(model, "front", (161, 120))


def test_the_spool_keeps_frames_in_memory_then_in_a_file(tmp_path) -> None:
    from aros_sim.video import _FrameSpool

    frames = [np.full((4, 6, 3), k, np.uint8) for k in range(5)]
    spool = _FrameSpool(str(tmp_path / "frames.rgb"), ram_bytes=2 * frames[0].nbytes)
    for f in frames:
        spool.append(f)
    assert spool.n == 5 and (tmp_path / "frames.rgb").exists()  # three went to the file
    back = list(spool.frames((4, 6, 3)))
    assert all(np.array_equal(a, b) for a, b in zip(back, frames, strict=True))
    back[0][:] = 9  # writable, for the overlay


def test_aros_run_renders_the_video_of_a_serial_rendering(model, tmp_path) -> None:
    """``aros run`` with rendering (the video rendered during the run where there are two
    cores): every output is there, ``timings`` has its keys, and the video's frames are
    those that ``render_video`` makes from the written record afterwards."""
    import json
    import subprocess

    from aros_sim.execute import Executor
    from aros_sim.scenario import load_scenario
    from aros_sim.video import render_video

    scenario = tmp_path / "s.toml"
    scenario.write_text('[[movements]]\ntype = "request"\narm = "right"\n')
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "aros_sim.cli", "run", str(scenario), "--out",
                        str(out), "--size", "160x120", "--quiet"], capture_output=True,
                       text=True, timeout=300, check=False)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "result.json").read_text())
    assert set(doc["timings"]) == {"plan", "plan_cpu", "simulate", "other", "write", "render",
                                   "encode", "plots"}
    assert (out / "panels.png").is_file() == bool(doc["panels"])
    assert len(list(out.glob("panel_*.png"))) == len(doc["panels"])
    rec = dict(np.load(out / "trajectory.npz"))
    world = Executor(load_scenario(scenario)).model  # (``model``: the GL backend is set)
    serial = render_video(
        world, rec["time"], rec["qpos"], tmp_path / "serial.mp4",
        segments=[(m["t_start"], m["t_end"], m["name"]) for m in doc["movements"]],
        panels=[(p["time"], p["letter"], p["caption"]) for p in doc["panels"]],
        size=SMALL, progress=False, mocap_pos=rec["mocap_pos"], mocap_quat=rec["mocap_quat"],
        workers=1)  # fmt: skip
    ours, theirs = _frames(out / "video.mp4"), _frames(serial.path)
    assert len(ours) == len(theirs) == round((rec["time"][-1] - rec["time"][0]) * 30)
    assert all(np.array_equal(a, b) for a, b in zip(ours, theirs, strict=True))


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("group", [True, False], ids=["ctrl-c", "kill-int"])
def test_ctrl_c_stops_the_video_worker_too(model, group: bool, tmp_path: Path) -> None:
    import tempfile
    import time

    from test_cli import _assert_clean_interrupt, _interrupt

    spools = set(Path(tempfile.gettempdir()).glob("aros-video-*"))
    t0 = time.monotonic()
    r, sid = _interrupt(["demo", "--out", str(tmp_path / "demo")],
                        ready=lambda pid: time.monotonic() - t0 > 8.0, group=group)
    _assert_clean_interrupt(r, sid)  # the main process and the video's worker are gone
    assert list(tmp_path.iterdir()) == []
    assert set(Path(tempfile.gettempdir()).glob("aros-video-*")) <= spools
