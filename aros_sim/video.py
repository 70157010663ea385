"""The video of a run: H.264 mp4 at a fixed frame rate (imageio-ffmpeg), sampled from the recorded
``qpos`` at ``1 / fps``, with the current movement and the time drawn on each frame and a thin
timeline of the movements (and ticks at the panel times) along the bottom edge.

On several cores the frames are split into contiguous parts, one per worker process (this
process renders the first): each part is rendered and encoded on its own (software OpenGL
renders a frame on one core, the encoder runs beside it) and the parts are joined without
re-encoding (ffmpeg's concat demuxer). Every frame is rendered from the same pose with the
same settings either way.

:class:`LiveVideo` renders a run's frames in a worker process while the run goes on (after
each movement, the frames its record now covers), keeps them raw, and at the end draws the
overlay (its timeline spans the whole run) and encodes them: the frames of
:func:`render_video` for the same record, most of their rendering done beside the run.
"""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import tempfile
import time as _time
from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from aros_sim.errors import RenderError
from aros_sim.render import (
    Panel,
    QposTrajectory,
    RenderPreset,
    SceneRenderer,
    Segment,
    active_segment,
    as_panels,
    as_segments,
    draw_text_box,
    frame_times,
    make_folder,
    resolve_camera,
    validate_size,
)

if TYPE_CHECKING:
    import mujoco

log = logging.getLogger(__name__)

#: Timeline colours (RGB): movements alternate between two blues, the elapsed part is brighter.
_TIMELINE_COLOURS = ((70, 130, 200), (40, 90, 150))
_TIMELINE_IDLE = (90, 90, 90)


@dataclass(frozen=True)
class VideoInfo:
    """What ``render_video`` wrote."""

    path: Path
    n_frames: int
    fps: float
    size: tuple[int, int]  #: (width, height) [px]
    duration_s: float  #: video length [s] = n_frames / fps
    wall_s: float  #: time spent rendering and encoding [s]
    #: Wall seconds: ``render`` (posing, drawing and overlays, the parts side by side) and
    #: ``encode`` (waiting on the encoder beyond that, and joining the parts).
    timings: dict[str, float] = field(default_factory=dict)
    workers: int = 1  #: processes that rendered parts

    @property
    def render_fps(self) -> float:
        """Frames rendered and encoded per second of wall time."""
        return self.n_frames / self.wall_s if self.wall_s > 0 else float("inf")


def draw_overlay(
    rgb: np.ndarray,
    t: float,
    segments: list[Segment],
    t_start: float,
    t_end: float,
    panel_times: Sequence[float] = (),
) -> np.ndarray:
    """Draw the current movement (top left), the time (top right) and the timeline (in place).

    The timeline along the bottom edge shows the movements as alternating blue blocks, the
    elapsed part brighter, and ticks at ``panel_times`` [s] (the snapshots of the panel sheet).
    """
    seg = active_segment(segments, t)
    # two movements under way at once (both arms): both, one line each
    both = [s.label for s in segments if s.t_start < t < s.t_end]
    if len(both) > 1:
        draw_text_box(rgb, both, "top-left")
    elif seg is not None:
        draw_text_box(rgb, [seg.label], "top-left")
    draw_text_box(rgb, [f"t = {t:5.2f} s"], "top-right")
    _draw_timeline(rgb, t, segments, t_start, t_end, panel_times)
    return rgb


def _draw_timeline(
    rgb: np.ndarray,
    t: float,
    segments: list[Segment],
    t_start: float,
    t_end: float,
    panel_times: Sequence[float],
) -> None:
    h, w = rgb.shape[:2]
    bar = max(3, h // 120)
    span = max(t_end - t_start, 1e-9)

    def x_of(tt: float) -> int:
        return int(round(np.clip((tt - t_start) / span, 0.0, 1.0) * w))

    strip = rgb[h - bar :]
    strip[:] = _TIMELINE_IDLE
    for k, s in enumerate(segments):
        strip[:, x_of(s.t_start) : x_of(s.t_end)] = _TIMELINE_COLOURS[k % 2]
    cursor = x_of(t)
    strip[:, :cursor] = np.minimum(255, strip[:, :cursor].astype(np.int16) + 70).astype(np.uint8)
    strip[:, max(0, cursor - 1) : cursor + 1] = 255
    tick = rgb[h - 2 * bar : h - bar]
    for tp in panel_times:
        x = min(x_of(tp), w - 1)
        tick[:, max(0, x - 1) : x + 1] = (255, 200, 60)


#: The fewest frames a worker process is started for (its start-up costs about a second).
MIN_FRAMES_PER_WORKER = 60


@dataclass(frozen=True)
class _Part:
    """What one process renders and encodes: poses and times of consecutive frames, and
    the settings shared by all parts (picklable: sent to a worker process)."""

    model: mujoco.MjModel
    times: np.ndarray  #: (n,) [s]
    qpos: np.ndarray  #: (n, nq)
    mocap_pos: np.ndarray | None  #: (n, nmocap, 3) or None
    mocap_quat: np.ndarray | None
    path: str
    camera: str
    size: tuple[int, int]
    fps: float
    preset: str | RenderPreset
    crf: int
    overlay: tuple | None  #: (segments, t_start, t_end, panel_times), or None


def _pose_frames(trajectory: QposTrajectory, times: np.ndarray):
    """Per frame time, the pose: ``qpos`` (n, nq) and the mocap poses (or None)."""
    qpos = np.array([trajectory(t) for t in times])
    mocap = [trajectory.mocap(t) for t in times]
    pos = None if trajectory.mocap_pos is None else np.array([m[0] for m in mocap])
    quat = None if trajectory.mocap_quat is None else np.array([m[1] for m in mocap])
    return qpos, pos, quat


def part_frames(part: _Part, renderer: SceneRenderer):
    """The RGB frames of ``part``, overlay drawn, one at a time."""
    for k, t in enumerate(part.times):
        rgb = renderer.render_qpos(
            part.qpos[k], None,
            None if part.mocap_pos is None else part.mocap_pos[k],
            None if part.mocap_quat is None else part.mocap_quat[k],
        )  # fmt: skip
        if part.overlay is not None:
            draw_overlay(rgb, float(t), *part.overlay)
        yield rgb


def _encode_part(part: _Part, progress: bool = False, label: str = "") -> dict[str, float]:
    """Render and encode one part into ``part.path``; its wall seconds of rendering and of
    waiting on the encoder."""
    with SceneRenderer(part.model, part.camera, part.size, part.preset) as renderer:
        return _encode_frames(part.path, part.size, part.fps, part.crf,
                              part_frames(part, renderer), len(part.times), progress, label)


def _encode_frames(path: str, size: tuple[int, int], fps: float, crf: int, frames: Iterator,
                   n: int, progress: bool = False, label: str = "") -> dict[str, float]:
    """Encode ``n`` RGB frames of ``frames`` into ``path`` (H.264); the wall seconds spent
    making the frames (``render``) and converting and encoding them (``encode``).

    OpenCV converts the frames to YUV 4:2:0 (BT.601, limited range, as ffmpeg does): ffmpeg's
    own conversion took 2.6 of its 6.6 ms a frame at 640x480; OpenCV's takes 0.6 ms (its
    chroma is the mean of each 2x2 block, ffmpeg's a bicubic filter: 300 frames of the demo
    came out 0.7 dB closer to the rendered frames, in a file of the same size).
    """
    import cv2
    from imageio_ffmpeg import write_frames
    from tqdm import tqdm

    render_s = encode_s = 0.0
    writer = write_frames(
        path,
        size,
        fps=fps,
        codec="libx264",
        quality=None,
        pix_fmt_in="yuv420p",
        macro_block_size=1,
        ffmpeg_log_level="error",
        output_params=["-crf", str(crf), "-preset", "superfast", "-movflags", "+faststart"],
    )
    try:
        writer.send(None)  # start ffmpeg
        for _ in tqdm(range(n), desc=label, unit="frame", disable=not progress):
            t0 = _time.perf_counter()
            rgb = next(frames)
            t1 = _time.perf_counter()
            writer.send(cv2.cvtColor(rgb, cv2.COLOR_RGB2YUV_I420))
            render_s += t1 - t0
            encode_s += _time.perf_counter() - t1
    except (OSError, RuntimeError) as err:  # ffmpeg died (disk full, bad path...)
        raise RenderError(f"could not encode {path}: {err}") from err
    finally:
        t1 = _time.perf_counter()
        writer.close()
        encode_s += _time.perf_counter() - t1
    return {"render": render_s, "encode": encode_s}


def default_workers() -> int:
    """Processes for rendering a video: the cores this process may use, at most 2 (the
    parts also share the encoders' work)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    return max(1, min(2, cores))


def _join_parts(parts: Sequence[str], path: Path) -> None:
    """Concatenate H.264 parts of identical settings into ``path`` without re-encoding."""
    from imageio_ffmpeg import get_ffmpeg_exe

    listing = Path(parts[0]).parent / "parts.txt"
    # ffmpeg's concat demuxer reads relative names relative to the listing's own folder:
    # absolute ones work whatever the output folder is (``--out out/x`` included)
    listing.write_text("".join(f"file '{Path(p).resolve()}'\n" for p in parts))
    cmd = [get_ffmpeg_exe(), "-y", "-loglevel", "error", "-f", "concat", "-safe", "0", "-i",
           os.fspath(listing), "-c", "copy", "-movflags", "+faststart", os.fspath(path)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RenderError(f"could not join the video's parts into {path}: "
                          f"{done.stderr.strip().splitlines()[-1:] or done.returncode}")


def render_video(
    model: mujoco.MjModel,
    time: np.ndarray,
    qpos: np.ndarray,
    path: str | os.PathLike,
    *,
    segments: Iterable[Segment | tuple[float, float, str]] = (),
    panels: Iterable[Panel | tuple[float, str, str]] = (),
    camera: str = "front",
    size: tuple[int, int] = (640, 480),
    fps: float = 30.0,
    preset: str | RenderPreset = "fast",
    overlay: bool = True,
    progress: bool = True,
    crf: int = 20,
    mocap_pos: np.ndarray | None = None,
    mocap_quat: np.ndarray | None = None,
    workers: int = 1,
) -> VideoInfo:
    """Render the recorded run as an H.264 mp4.

    The video lasts as long as the record: ``round((time[-1] - time[0]) * fps)`` frames, the
    k-th showing ``qpos`` interpolated at ``time[0] + k / fps``.

    Args:
        model: The scene's model.
        time: Recorded times [s], shape ``(n,)``.
        qpos: Recorded ``qpos``, shape ``(n, nq)``.
        path: Output ``.mp4``; its folder is created.
        segments: ``(t_start [s], t_end [s], label)`` per movement, for the overlay.
        panels: ``(time [s], letter, caption)`` of the panel sheet, ticked on the timeline.
        camera: Camera name; unknown names raise ``RenderError`` listing the model's cameras.
        size: ``(width, height)`` [px]; both even (yuv420p).
        fps: Frame rate [1/s].
        preset: Rendering quality, ``"fast"`` by default.
        overlay: Draw the movement, the time and the timeline.
        progress: Show a tqdm progress bar (on stderr).
        crf: x264 constant rate factor (lower is better quality; 18-23 is visually good).
        mocap_pos, mocap_quat: Recorded mocap poses, ``(n, nmocap, 3)`` and ``(n, nmocap, 4)``,
            if mocap bodies (the partner's hand) move during the run.
        workers: Processes that render parts of the video side by side (this one among them;
            fewer when there are under ``MIN_FRAMES_PER_WORKER`` frames each);
            :func:`default_workers` gives the cores' count.
    """
    size = validate_size(size, even=True)
    resolve_camera(model, camera)  # a bad camera fails here, before any worker starts
    trajectory = QposTrajectory(model, time, qpos, mocap_pos, mocap_quat)
    times = frame_times(trajectory.t_start, trajectory.t_end, fps)
    path = Path(path)
    make_folder(path.parent)
    t0 = _time.perf_counter()
    poses = _pose_frames(trajectory, times)
    shown = _overlay_of(segments, panels, trajectory, overlay)
    n_parts = max(1, min(int(workers), len(times) // MIN_FRAMES_PER_WORKER))
    bounds = np.linspace(0, len(times), n_parts + 1).round().astype(int)

    def part(k: int, out: str) -> _Part:
        rows = slice(bounds[k], bounds[k + 1])
        return _Part(model, times[rows], poses[0][rows],
                     None if poses[1] is None else poses[1][rows],
                     None if poses[2] is None else poses[2][rows],
                     out, camera, size, fps, preset, crf, shown)

    label = f"video {path.name}"
    if n_parts == 1:
        timings = _encode_part(part(0, os.fspath(path)), progress, label)
    else:
        timings = _encode_parts(path, [part(k, "") for k in range(n_parts)], progress, label)
    wall = _time.perf_counter() - t0
    info = VideoInfo(path, len(times), fps, size, len(times) / fps, wall, timings, n_parts)
    log.info(
        "wrote %s: %d frames, %.2f s at %g fps, %dx%d, in %.1f s (%.1f frames/s, %d part(s))",
        path, info.n_frames, info.duration_s, fps, *size, wall, info.render_fps, n_parts,
    )  # fmt: skip
    return info


def _encode_parts(path: Path, parts: list[_Part], progress: bool,
                  label: str) -> dict[str, float]:
    """Encode the parts side by side (the first here, each other one in a worker process,
    :mod:`aros_sim.jobs`: a forked GL context is unsafe), then join them into ``path``."""
    from dataclasses import replace

    from aros_sim import jobs
    from aros_sim.errors import ArosError

    folder = tempfile.mkdtemp(prefix=f".{path.stem}-parts-", dir=path.parent)
    try:
        parts = [replace(p, path=os.path.join(folder, f"part{k}.mp4"))
                 for k, p in enumerate(parts)]
        t0 = _time.perf_counter()
        workers = [jobs.start(_encode_part, p) for p in parts[1:]]
        failed = []
        try:
            mine = _encode_part(parts[0], progress, f"{label} (part 1 of {len(parts)})")
        finally:
            for w in workers:
                try:
                    w.wait()
                except ArosError as err:
                    failed.append(str(err))
        if failed:
            raise RenderError(f"could not render a part of {path}: {failed[0]}")
        rendered = _time.perf_counter() - t0
        t0 = _time.perf_counter()
        _join_parts([p.path for p in parts], path)
        joined = _time.perf_counter() - t0
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    # The parts ran side by side: rendering lasted until the last one was done, less what
    # this process spent waiting on its own encoder.
    return {"render": rendered - mine["encode"], "encode": mine["encode"] + joined}


# ----------------------------------------------------------------------------- during the run


class LiveVideo:
    """A run's video, rendered by a worker process while the run goes on.

    After each movement, :meth:`extend` with the record so far sends the poses of the frames
    it now covers (a record's past rows are final, and a frame is sampled only from rows
    before the record's last); the worker renders them into a spool of raw frames. The overlay
    cannot be drawn yet (the timeline spans the whole run and ticks the panel times), so
    :meth:`finish` sends the last frames' poses and the overlay, and the worker draws it on
    every spooled frame and encodes the video. The frames are those of :func:`render_video`
    for the same record: the same times, poses, renderer settings and overlay.

    Example:
        >>> video = LiveVideo(model, "front", (640, 480))
        >>> executor.run(progress=lambda r: video.extend(**recording_arrays()))
        >>> video.finish(tmp / "video.mp4", **recording_arrays(), segments=..., panels=...)
        >>> info = video.wait()
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        camera: str = "front",
        size: tuple[int, int] = (640, 480),
        fps: float = 30.0,
        preset: str | RenderPreset = "fast",
        crf: int = 20,
    ) -> None:
        from aros_sim import jobs

        self.model, self.camera, self.fps, self.crf = model, camera, float(fps), crf
        self.size = validate_size(size, even=True)
        resolve_camera(model, camera)
        frame_times(0.0, 0.0, fps)  # a bad fps fails here
        self._spool_dir = tempfile.mkdtemp(prefix="aros-video-")
        self._spool = os.path.join(self._spool_dir, "frames.rgb")
        # one rasteriser thread (llvmpipe's default is one per core): the run goes on on the
        # other core (a GPU driver ignores the variable)
        self._job = jobs.start(_spool_frames, model, self._spool, camera, self.size, preset,
                               inbox=True, env={"LP_NUM_THREADS": "1"})
        self._t_start: float | None = None
        self._sent = 0  #: frames sent to the worker
        self._t0 = _time.perf_counter()
        self._finished = False

    @property
    def frames_sent(self) -> int:
        """Frames whose poses the worker has been given."""
        return self._sent

    def extend(self, time: np.ndarray, qpos: np.ndarray, mocap_pos: np.ndarray | None = None,
               mocap_quat: np.ndarray | None = None) -> None:
        """Send the frames that the record so far covers (see the class docstring); the
        arrays are those of :func:`render_video`, of the whole record up to now."""
        if self._finished:
            raise RenderError("extend() called after finish()")
        if len(time) == 0:
            return
        trajectory = QposTrajectory(self.model, time, qpos, mocap_pos, mocap_quat)
        if self._t_start is None:
            self._t_start = trajectory.t_start
        # frames up to floor(span * fps) - 1 lie a frame's time or more before the last row
        ready = int(np.floor((trajectory.t_end - self._t_start) * self.fps))
        self._send(trajectory, ready)

    def finish(
        self,
        path: str | os.PathLike,
        time: np.ndarray,
        qpos: np.ndarray,
        mocap_pos: np.ndarray | None = None,
        mocap_quat: np.ndarray | None = None,
        *,
        segments: Iterable[Segment | tuple[float, float, str]] = (),
        panels: Iterable[Panel | tuple[float, str, str]] = (),
        overlay: bool = True,
    ) -> None:
        """Send the rest of the frames of the whole record and the overlay, and let the
        worker write the video to ``path``; :meth:`wait` for it."""
        trajectory = QposTrajectory(self.model, time, qpos, mocap_pos, mocap_quat)
        if self._t_start is None:
            self._t_start = trajectory.t_start
        if trajectory.t_start != self._t_start:
            raise RenderError(f"the record starts at {trajectory.t_start} s, its first part "
                              f"at {self._t_start} s")
        times = frame_times(trajectory.t_start, trajectory.t_end, self.fps)
        self._send(trajectory, len(times))
        shown = _overlay_of(segments, panels, trajectory, overlay)
        self.path = Path(path)
        make_folder(self.path.parent)
        self._finish_order = _Finish(os.fspath(self.path), times, self.fps, self.crf, shown)
        self._call(self._job.send, ("finish", self._finish_order))
        self._finished, self._finished_at = True, _time.time()

    def wait(self, since: float | None = None) -> VideoInfo:
        """Wait for the video.

        Args:
            since: A ``time.time()`` from which on to count the ``timings`` (default: the
                call of :meth:`finish`): ``render``, the wall seconds until the worker had
                rendered every frame; ``encode``, from then (or ``since``) until the video
                was written (the overlay and the encoding).
        """
        if not self._finished:
            raise RenderError("wait() called before finish()")
        try:
            done = self._call(self._job.wait)
        finally:
            self._job = None
            shutil.rmtree(self._spool_dir, ignore_errors=True)
        since = self._finished_at if since is None else since
        timings = {"render": max(0.0, done["render"] - since),
                   "encode": max(0.0, done["encode"] - max(done["render"], since))}
        times = self._finish_order.times
        info = VideoInfo(self.path, len(times), self.fps, self.size, len(times) / self.fps,
                         _time.perf_counter() - self._t0, timings, 1)
        log.info("wrote %s: %d frames, %.2f s at %g fps, %dx%d, rendered during the run",
                 self.path, info.n_frames, info.duration_s, self.fps, *self.size)
        return info

    def close(self) -> None:
        """Stop the worker if it still runs (a run that failed or was interrupted)."""
        if self._job is not None:
            self._job.kill()
            self._job = None
        shutil.rmtree(self._spool_dir, ignore_errors=True)

    def __enter__(self) -> LiveVideo:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _send(self, trajectory: QposTrajectory, upto: int) -> None:
        if upto <= self._sent:
            return
        times = self._t_start + np.arange(self._sent, upto) / self.fps  # as frame_times
        self._call(self._job.send, ("frames", *_pose_frames(trajectory, times)))
        self._sent = upto

    def _call(self, fn, *args):
        from aros_sim.errors import ArosError

        try:
            return fn(*args)
        except ArosError as err:
            raise RenderError(f"the video's worker failed: {err}") from err


@dataclass(frozen=True)
class _Finish:
    """The worker's last order: where to write the video, its frame times and settings."""

    path: str
    times: np.ndarray  #: (n,) [s]
    fps: float
    crf: int
    overlay: tuple | None  #: (segments, t_start, t_end, panel_times), or None


def _overlay_of(segments, panels, trajectory: QposTrajectory, overlay: bool) -> tuple | None:
    """What ``draw_overlay`` needs besides the frame and its time, or None (no overlay)."""
    if not overlay:
        return None
    panel_times = [p.time for p in as_panels(panels)]
    return as_segments(segments), trajectory.t_start, trajectory.t_end, panel_times


#: Raw frames a :class:`LiveVideo` worker keeps in memory (2 GiB: the demo's 1691 frames of
#: 640x480 take 1.5 GiB); later ones go to a file. Written all to the disk here, they slowed
#: the run beside them (the demo's ``other`` stage 11 -> 24-28 s, the kernel's write-back).
SPOOL_RAM_BYTES = 2 << 30


class _FrameSpool:
    """Raw RGB frames, in order: in memory up to ``ram_bytes``, the rest in a file."""

    def __init__(self, path: str, ram_bytes: int = SPOOL_RAM_BYTES) -> None:
        self._path, self._room = path, ram_bytes
        self._ram: deque[bytes] = deque()
        self._file = None
        self.n = 0

    def append(self, rgb: np.ndarray) -> None:
        frame = np.ascontiguousarray(rgb).tobytes()
        if len(frame) <= self._room:
            self._ram.append(frame)
            self._room -= len(frame)
        else:
            if self._file is None:
                self._file = open(self._path, "wb")  # noqa: SIM115 (closed by frames())
            self._file.write(frame)
        self.n += 1

    def frames(self, shape: tuple[int, int, int]) -> Iterator[np.ndarray]:
        """The frames as writable ``shape`` uint8 arrays, each once (memory is freed)."""
        while self._ram:
            yield np.frombuffer(self._ram.popleft(), np.uint8).reshape(shape).copy()
        if self._file is not None:
            self._file.close()
            size = int(np.prod(shape))
            with open(self._path, "rb") as f:
                while chunk := f.read(size):
                    yield np.frombuffer(chunk, np.uint8).reshape(shape).copy()


def _spool_frames(model: mujoco.MjModel, spool: str, camera: str, size: tuple[int, int],
                  preset: str | RenderPreset, inbox: Iterator) -> dict:
    """The worker of :class:`LiveVideo`: render the poses it is sent into a spool of raw
    frames, then, on the order to finish, draw the overlay on each frame and encode them."""
    width, height = size
    finish = None
    frames = _FrameSpool(spool)
    with SceneRenderer(model, camera, size, preset) as renderer:
        for message in inbox:
            if message[0] == "finish":
                finish = message[1]
                continue
            _, qpos, pos, quat = message
            for k in range(len(qpos)):
                frames.append(renderer.render_qpos(qpos[k], None,
                                                   None if pos is None else pos[k],
                                                   None if quat is None else quat[k]))
    if finish is None:
        raise RenderError("the video's worker got no order to finish")
    if frames.n != len(finish.times):
        raise RenderError(f"the video's worker rendered {frames.n} frames of {len(finish.times)}")
    rendered = _time.time()

    def drawn() -> Iterator[np.ndarray]:
        for t, rgb in zip(finish.times, frames.frames((height, width, 3)), strict=True):
            if finish.overlay is not None:
                draw_overlay(rgb, float(t), *finish.overlay)
            yield rgb

    _encode_frames(finish.path, size, finish.fps, finish.crf, drawn(), len(finish.times))
    return {"render": rendered, "encode": _time.time()}  # when each ended (time.time())
