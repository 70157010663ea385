"""The panel sheet: snapshots of a run at its panel times (A-L in the paper), each labelled with
its letter and caption, composed into one image with OpenCV, plus each panel as its own PNG.
"""

from __future__ import annotations

import logging
import math
import os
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
    as_panels,
    draw_text_box,
    make_folder,
    save_png,
)

if TYPE_CHECKING:
    import mujoco

log = logging.getLogger(__name__)

#: Sheet background and gap between panels.
_BACKGROUND = 255
_GAP_FRACTION = 0.02  # of a panel's width


@dataclass(frozen=True)
class PanelSheet:
    """What ``render_panels`` wrote."""

    sheet_path: Path  #: the composed sheet
    panel_paths: tuple[Path, ...]  #: one PNG per panel, in panel order
    sheet: np.ndarray  #: the sheet as RGB uint8
    panels: tuple[np.ndarray, ...]  #: the labelled panels as RGB uint8


def panel_label(panel: Panel) -> str:
    """The text drawn on a panel, e.g. ``"B grasp wheel"`` (a caption may repeat the letter)."""
    caption = panel.caption.strip()
    if caption.split(" ", 1)[0] == panel.letter:
        return caption
    return f"{panel.letter} {caption}".strip()


def label_panel(rgb: np.ndarray, panel: Panel) -> np.ndarray:
    """Draw the panel's letter and caption in its top-left corner (returns a labelled copy);
    a caption's further lines (what each arm does, when both work) go smaller below."""
    first, *rest = panel_label(panel).split("\n")
    out = draw_text_box(rgb.copy(), [first], "top-left", scale=1.1)
    return draw_text_box(out, rest, "bottom-left", scale=0.8) if rest else out


def compose_sheet(images: Sequence[np.ndarray], columns: int = 4) -> np.ndarray:
    """Tile equally sized RGB images row by row on a white sheet with thin gaps.

    Args:
        images: ``(h, w, 3)`` uint8 images, all the same shape.
        columns: Panels per row; the last row is left-aligned if incomplete.
    """
    if not images:
        raise RenderError("compose_sheet needs at least one image")
    shapes = {img.shape for img in images}
    if len(shapes) != 1:
        raise RenderError(f"panel images differ in shape: {sorted(shapes)}")
    if columns < 1:
        raise RenderError(f"columns must be at least 1, got {columns}")
    h, w, c = images[0].shape
    cols = min(columns, len(images))
    rows = math.ceil(len(images) / cols)
    gap = max(2, round(_GAP_FRACTION * w))
    sheet = np.full(
        (rows * h + (rows + 1) * gap, cols * w + (cols + 1) * gap, c), _BACKGROUND, np.uint8
    )
    for k, img in enumerate(images):
        r, q = divmod(k, cols)
        y, x = gap + r * (h + gap), gap + q * (w + gap)
        sheet[y : y + h, x : x + w] = img
    return sheet


def render_panels(
    model: mujoco.MjModel,
    time: np.ndarray,
    qpos: np.ndarray,
    panels: Iterable[Panel | tuple[float, str, str]],
    out_dir: str | os.PathLike,
    *,
    camera: str = "front",
    size: tuple[int, int] = (640, 480),
    preset: str | RenderPreset = "stills",
    columns: int = 4,
    sheet_name: str = "panels.png",
    mocap_pos: np.ndarray | None = None,
    mocap_quat: np.ndarray | None = None,
) -> PanelSheet:
    """Render the snapshot of each panel and write the sheet and the single panels.

    Writes ``out_dir/panels.png`` and ``out_dir/panel_<letter>.png`` (e.g. ``panel_A.png``).

    Args:
        model: The scene's model.
        time: Recorded times [s], shape ``(n,)``.
        qpos: Recorded ``qpos``, shape ``(n, nq)``; interpolated at each panel's time.
        panels: ``(time [s], letter, caption)`` per snapshot, e.g. ``(0.0, "A", "request")``.
        camera: Camera name; unknown names raise ``RenderError`` listing the model's cameras.
        size: ``(width, height)`` of one panel [px].
        preset: Rendering quality, ``"stills"`` by default.
        columns: Panels per row of the sheet (4: A-L as 4 x 3).
        mocap_pos, mocap_quat: Recorded mocap poses, ``(n, nmocap, 3)`` and ``(n, nmocap, 4)``,
            if mocap bodies (the partner's hand) move during the run.
    """
    panels = as_panels(panels)
    if not panels:
        raise RenderError("no panels to render")
    trajectory = QposTrajectory(model, time, qpos, mocap_pos, mocap_quat)
    for p in panels:
        if not trajectory.t_start <= p.time <= trajectory.t_end:
            log.warning(
                "panel %s at %.3f s is outside the run [%.3f, %.3f] s; using the nearest end",
                p.letter, p.time, trajectory.t_start, trajectory.t_end,
            )  # fmt: skip
    out = make_folder(out_dir)
    images = []
    with SceneRenderer(model, camera, size, preset) as renderer:
        for p in panels:
            images.append(label_panel(renderer.render_at(trajectory, p.time), p))
    paths = []
    for p, img in zip(panels, images, strict=True):
        path = out / f"panel_{_safe(p.letter)}.png"
        save_png(path, img)
        paths.append(path)
    sheet = compose_sheet(images, columns)
    sheet_path = out / sheet_name
    save_png(sheet_path, sheet)
    log.info("wrote %s (%d panels, %dx%d each)", sheet_path, len(images), *size)
    return PanelSheet(sheet_path, tuple(paths), sheet, tuple(images))


def _safe(text: str) -> str:
    """A file-name-safe version of a panel letter."""
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in text) or "panel"
