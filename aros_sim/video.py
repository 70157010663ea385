"""The video of a run: H.264 mp4 at a fixed frame rate (imageio-ffmpeg), sampled from the recorded
``qpos`` at ``1 / fps``, with the current movement and the time drawn on each frame and a thin
timeline of the movements (and ticks at the panel times) along the bottom edge.
"""

from __future__ import annotations

import logging
import os
import time as _time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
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
    if seg is not None:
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
    """
    from imageio_ffmpeg import write_frames
    from tqdm import tqdm

    size = validate_size(size, even=True)
    segments = as_segments(segments)
    panel_times = [p.time for p in as_panels(panels)]
    trajectory = QposTrajectory(model, time, qpos, mocap_pos, mocap_quat)
    times = frame_times(trajectory.t_start, trajectory.t_end, fps)
    path = Path(path)
    make_folder(path.parent)
    t0 = _time.perf_counter()
    with SceneRenderer(model, camera, size, preset) as renderer:
        writer = write_frames(
            os.fspath(path),
            size,
            fps=fps,
            codec="libx264",
            quality=None,
            macro_block_size=1,
            ffmpeg_log_level="error",
            output_params=["-crf", str(crf), "-preset", "superfast", "-movflags", "+faststart"],
        )
        try:
            writer.send(None)  # start ffmpeg
            for t in tqdm(times, desc=f"video {path.name}", unit="frame", disable=not progress):
                rgb = renderer.render_at(trajectory, t)
                if overlay:
                    draw_overlay(
                        rgb, t, segments, trajectory.t_start, trajectory.t_end, panel_times
                    )
                writer.send(np.ascontiguousarray(rgb))
        except (OSError, RuntimeError) as err:  # ffmpeg died (disk full, bad path...)
            raise RenderError(f"could not encode {path}: {err}") from err
        finally:
            writer.close()
    wall = _time.perf_counter() - t0
    info = VideoInfo(path, len(times), fps, size, len(times) / fps, wall)
    log.info(
        "wrote %s: %d frames, %.2f s at %g fps, %dx%d, in %.1f s (%.1f frames/s)",
        path, info.n_frames, info.duration_s, fps, *size, wall, info.render_fps,
    )  # fmt: skip
    return info
