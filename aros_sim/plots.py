"""The plots of a run (matplotlib, Agg, PNG): joint angles and velocities over the whole run and
per movement, the palms' paths in a top and a side view with the obstacles drawn, and the joint
tracking error over time. Angles are shown in degrees, positions in metres.

The functions take plain arrays; ``arm_trajectories``, ``reference_from_ctrl`` and
``obstacles_from_model`` extract them from a model and a recorded run, and ``write_plots`` does
everything at once.
"""

from __future__ import annotations

import logging
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from aros_sim.errors import RenderError
from aros_sim.render import Segment, as_segments, make_folder

if TYPE_CHECKING:
    import mujoco
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

log = logging.getLogger(__name__)

_DPI = 150
#: An arm is drawn in a movement's figure if one of its joints moves more than this [deg].
_MOVING_DEG = 0.5
_SEGMENT_SHADES = ("#e8eef7", "#f7f1e6")
#: Obstacle fills: grey for the first (the table, as context), then tab20's light shades.
_OBSTACLE_COLOURS = (
    "#c7c7c7", "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5",
    "#c49c94", "#f7b6d2", "#dbdb8d", "#9edae5",
)  # fmt: skip


@dataclass(frozen=True)
class Obstacle:
    """An obstacle for the path plots: its convex parts as points in the world frame [m]."""

    name: str
    parts: tuple[np.ndarray, ...]  #: one (k, 3) array [m] per convex part (e.g. per geom)
    color: str | None = None  #: matplotlib colour; None picks from a muted palette


# ----------------------------------------------------------------------------- data extraction


def arm_trajectories(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    qvel: np.ndarray,
    joint_names: Mapping[str, Sequence[str]],
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Joint angles [rad] and velocities [rad/s] of each arm, each ``(n, n_joints)``.

    Args:
        joint_names: Arm name -> its joint names, e.g. ``{"right": ["right_j1", ...]}``.
    """
    q, qd = {}, {}
    for arm, names in joint_names.items():
        qadr, dadr = [], []
        for name in names:
            try:
                joint = model.joint(name)
            except KeyError:
                raise RenderError(f"joint {name!r} of arm {arm!r} is not in the model") from None
            qadr.append(int(joint.qposadr[0]))
            dadr.append(int(joint.dofadr[0]))
        q[arm] = np.asarray(qpos)[:, qadr]
        qd[arm] = np.asarray(qvel)[:, dadr]
    return q, qd


def reference_from_ctrl(
    model: mujoco.MjModel, ctrl: np.ndarray, joint_names: Mapping[str, Sequence[str]]
) -> dict[str, np.ndarray]:
    """The commanded joint angles [rad] of each arm, read from its position servos' ``ctrl``.

    Raises:
        RenderError: A joint is not driven by a position servo (``<position>``: fixed gain kp,
            affine bias -kp q), so its ``ctrl`` is no joint angle.
    """
    import mujoco

    by_joint = {
        int(model.actuator_trnid[a, 0]): a
        for a in range(model.nu)
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
    }
    ref = {}
    for arm, names in joint_names.items():
        cols = []
        for name in names:
            a = by_joint.get(int(model.joint(name).id))
            servo = (
                a is not None
                and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
                and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
                and model.actuator_gainprm[a, 0] > 0
                and np.isclose(model.actuator_biasprm[a, 1], -model.actuator_gainprm[a, 0])
            )
            if not servo:
                raise RenderError(
                    f"joint {name!r} is not driven by a position servo, so ctrl holds no "
                    "reference angle for it; pass its tracking error to plot_tracking_error"
                )
            cols.append(a)
        ref[arm] = np.asarray(ctrl)[:, cols]
    return ref


def _local_surface_points(model: mujoco.MjModel, g: int) -> np.ndarray | None:
    """Points on (or spanning) geom ``g``'s surface in its own frame, or None for planes etc."""
    import mujoco

    gtype, size = int(model.geom_type[g]), model.geom_size[g]  # int: np.int32 in (enums) is False
    k = np.arange(64)
    if gtype in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                 mujoco.mjtGeom.mjGEOM_CAPSULE):  # fmt: skip
        z = 1 - (2 * k + 1) / len(k)  # Fibonacci sphere
        r, phi = np.sqrt(1 - z**2), k * np.pi * (3 - np.sqrt(5))
        unit = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
        if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
            return unit * size[0]
        if gtype == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            return unit * size[:3]
        ball = unit * size[0]
        return np.vstack([ball + [0, 0, size[1]], ball - [0, 0, size[1]]])
    if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
        a = 2 * np.pi * k / len(k)
        rim = np.column_stack([size[0] * np.cos(a), size[0] * np.sin(a), np.zeros_like(a)])
        return np.vstack([rim + [0, 0, size[1]], rim - [0, 0, size[1]]])
    if gtype == mujoco.mjtGeom.mjGEOM_BOX:
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return signs * size[:3]
    if gtype == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[g]
        adr, num = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        return np.asarray(model.mesh_vert[adr : adr + num], dtype=float)
    return None


def obstacles_from_model(
    model: mujoco.MjModel, data: mujoco.MjData, names: Iterable[str | int]
) -> list[Obstacle]:
    """Obstacles from geom or body names (or body ids), posed as in ``data`` (forwarded).

    A body stands for all its collision geoms (those with ``contype`` or ``conaffinity``), or
    all its geoms if none collide.
    """
    import mujoco

    obstacles = []
    for name in names:
        if isinstance(name, int | np.integer):
            if not 0 <= name < model.nbody:
                raise RenderError(f"body id {name} out of range [0, {model.nbody})")
            gid, bid, name = -1, int(name), model.body(int(name)).name or f"body {name}"
        else:
            gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        if gid >= 0:
            geoms = [gid]
        else:
            if bid < 0:
                raise RenderError(f"obstacle {name!r} is neither a geom nor a body of the model")
            geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == bid]
            colliding = [g for g in geoms if model.geom_contype[g] or model.geom_conaffinity[g]]
            geoms = colliding or geoms
        points = []
        for g in geoms:
            local = _local_surface_points(model, g)
            if local is not None:
                points.append(data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T)
        if not points:
            raise RenderError(f"obstacle {name!r} has no geom that can be drawn (planes cannot)")
        obstacles.append(Obstacle(name, tuple(points)))
    return obstacles


# ----------------------------------------------------------------------------- helpers


def _new_figure(rows: int, cols: int, width: float, height: float) -> tuple[Figure, np.ndarray]:
    from matplotlib.figure import Figure  # no pyplot: no global state, no GUI backend

    fig = Figure(figsize=(width, height), layout="constrained")
    axes = np.atleast_2d(fig.subplots(rows, cols, squeeze=False))
    return fig, axes


def _save(fig: Figure, path: str | os.PathLike) -> Path:
    path = Path(path)
    make_folder(path.parent)
    try:
        fig.savefig(path, dpi=_DPI)
    except OSError as err:
        raise RenderError(f"could not write {os.fspath(path)!r}: {err}") from err
    log.info("wrote %s", path)
    return path


def _shade_segments(
    ax: Axes, segments: Sequence[Segment], labels: bool, t_start: float, t_end: float
) -> None:
    """Shade the movements in ``[t_start, t_end]`` [s]; label those wide enough to be read."""
    span = max(t_end - t_start, 1e-9)
    for k, s in enumerate(segments):
        a, b = max(s.t_start, t_start), min(s.t_end, t_end)
        if b <= a:  # empty, or outside the plotted time
            continue
        ax.axvspan(a, b, color=_SEGMENT_SHADES[k % 2], zorder=0, lw=0)
        if labels:
            text = (
                s.label if (b - a) / span >= 0.12 else str(k + 1) if (b - a) / span >= 0.02 else ""
            )
            ax.text(
                (a + b) / 2, 1.01, text, transform=ax.get_xaxis_transform(),
                ha="center", va="bottom", fontsize=6, clip_on=False,
            )  # fmt: skip


def _short(name: str, arm: str) -> str:
    """A joint name without its arm prefix, for legends (``right_shoulder_1`` -> ``shoulder_1``)."""
    return re.sub(rf"^{re.escape(arm)}[_-]?", "", name) or name


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_") or "movement"


def _joint_axes(
    axes: np.ndarray,
    col: int,
    time: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    names: Sequence[str],
    arm: str,
) -> None:
    ax_q, ax_v = axes[0, col], axes[1, col]
    for j in range(q.shape[1]):
        label = _short(names[j], arm) if j < len(names) else f"joint {j + 1}"
        ax_q.plot(time, np.degrees(q[:, j]), lw=1.2, label=label)
        ax_v.plot(time, np.degrees(qd[:, j]), lw=1.2)
    ax_q.set_title(f"{arm} arm", pad=12)  # above the movement labels
    ax_q.set_ylabel("joint angle [deg]")
    ax_v.set_ylabel("joint velocity [deg/s]")
    ax_v.set_xlabel("time [s]")
    ax_v.axhline(0.0, color="0.3", lw=0.6)
    ax_q.legend(fontsize=6, ncol=2, loc="best")
    for ax in (ax_q, ax_v):
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.set_xlim(time[0], time[-1])


# ----------------------------------------------------------------------------- plots


def plot_joint_profiles(
    time: np.ndarray,
    q: Mapping[str, np.ndarray],
    qd: Mapping[str, np.ndarray],
    joint_names: Mapping[str, Sequence[str]],
    path: str | os.PathLike,
    *,
    segments: Iterable[Segment | tuple[float, float, str]] = (),
    title: str | None = None,
) -> Path:
    """Joint angles (top) and velocities (bottom) of each arm (columns) over ``time``.

    Args:
        q: Arm name -> joint angles [rad], ``(n, n_joints)``.
        qd: Arm name -> joint velocities [rad/s], ``(n, n_joints)``.
        segments: Movements, shaded and labelled.
    """
    time = np.asarray(time, dtype=float)
    segments = as_segments(segments)
    arms = list(q)
    if not arms:
        raise RenderError("no arms to plot")
    fig, axes = _new_figure(2, len(arms), 5.5 * len(arms), 5.5)
    for col, arm in enumerate(arms):
        if q[arm].shape[0] != len(time) or qd[arm].shape != q[arm].shape:
            raise RenderError(
                f"arm {arm!r}: q {q[arm].shape} and qd {qd[arm].shape} do not match "
                f"{len(time)} samples"
            )
        for row in (0, 1):
            _shade_segments(axes[row, col], segments, row == 0, time[0], time[-1])
        _joint_axes(axes, col, time, q[arm], qd[arm], joint_names.get(arm, ()), arm)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_movement_profiles(
    time: np.ndarray,
    q: Mapping[str, np.ndarray],
    qd: Mapping[str, np.ndarray],
    joint_names: Mapping[str, Sequence[str]],
    segments: Iterable[Segment | tuple[float, float, str]],
    out_dir: str | os.PathLike,
) -> list[Path]:
    """One figure per movement, ``joints_<k>_<label>.png``, with the arms that move in it.

    Within a movement the velocity profiles are bell-shaped; a bounce shows as a second lobe
    of opposite sign in the joints it involves.
    """
    time = np.asarray(time, dtype=float)
    paths = []
    for k, seg in enumerate(as_segments(segments), start=1):
        sel = (time >= seg.t_start) & (time <= seg.t_end)
        if sel.sum() < 2:
            log.warning("movement %r has fewer than 2 samples; no plot", seg.label)
            continue
        moving = {
            arm: v
            for arm, v in q.items()
            if np.degrees(np.ptp(v[sel], axis=0)).max(initial=0.0) > _MOVING_DEG
        }
        arms = list(moving) or list(q)
        path = Path(out_dir) / f"joints_{k:02d}_{_slug(seg.label)}.png"
        paths.append(
            plot_joint_profiles(
                time[sel],
                {a: q[a][sel] for a in arms},
                {a: qd[a][sel] for a in arms},
                joint_names,
                path,
                title=f"{k}. {seg.label} ({seg.t_start:.2f}-{seg.t_end:.2f} s)",
            )
        )
    return paths


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points (Andrew's monotone chain), counter-clockwise."""
    pts = np.unique(points, axis=0)
    if len(pts) < 3:
        return pts

    def turns_left(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]) > 0

    def chain(seq: np.ndarray) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2 and not turns_left(out[-2], out[-1], p):
                out.pop()
            out.append(p)
        return out

    lower, upper = chain(pts), chain(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _in_window(ob: Obstacle, axes: tuple[int, int], lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether the obstacle's bounding box overlaps the view window on axes ``(i, j)``."""
    pts = np.vstack(ob.parts)[:, list(axes)]
    return bool(
        np.all(pts.min(axis=0) <= hi[list(axes)]) and np.all(pts.max(axis=0) >= lo[list(axes)])
    )


def plot_palm_paths(
    palm: Mapping[str, np.ndarray],
    path: str | os.PathLike,
    *,
    obstacles: Sequence[Obstacle] = (),
    title: str | None = None,
) -> Path:
    """The palms' paths in a top view (x-y) and a side view (x-z), obstacles as grey hulls.

    Args:
        palm: Arm name -> palm positions in the world frame [m], ``(n, 3)``.
        obstacles: Drawn as the convex hull of their points projected on each view's plane;
            those outside both views' windows are left out (and out of the legend).
    """
    paths = {arm: np.asarray(p, dtype=float) for arm, p in palm.items()}
    for arm, p in paths.items():
        if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0:
            raise RenderError(f"palm path of arm {arm!r} must be (n, 3), got {p.shape}")
    if not paths:
        raise RenderError("no palm paths to plot")
    every = np.vstack(list(paths.values()))
    lo, hi = every.min(axis=0), every.max(axis=0)
    # Equal, square windows around the paths in both views, with some context around them.
    centre, half = (lo + hi) / 2, max(0.15, 0.65 * float(np.max(hi - lo)))
    lo, hi = centre - half, centre + half
    fig, axes = _new_figure(1, 2, 11.0, 5.0)
    views = ((axes[0, 0], (0, 1), "top view"), (axes[0, 1], (0, 2), "side view"))
    # Colours by position in the list; obstacles wholly outside both windows are left out.
    shown = [
        (k, ob)
        for k, ob in enumerate(obstacles)
        if any(_in_window(ob, (i, j), lo, hi) for _, (i, j), _ in views)
    ]
    for ax, (i, j), name in views:
        for k, ob in shown:
            colour = ob.color or _OBSTACLE_COLOURS[k % len(_OBSTACLE_COLOURS)]
            for n, part in enumerate(ob.parts):
                hull = _hull(part[:, [i, j]])
                ax.fill(
                    hull[:, 0], hull[:, 1], fc=colour, ec="0.4", lw=0.6, alpha=0.8,
                    label=ob.name if n == 0 else None, zorder=1,
                )  # fmt: skip
        for arm, p in paths.items():
            (line,) = ax.plot(p[:, i], p[:, j], lw=1.6, label=f"{arm} palm", zorder=3)
            ax.plot(p[0, i], p[0, j], "o", color=line.get_color(), ms=5, zorder=4)
            ax.plot(p[-1, i], p[-1, j], "s", color=line.get_color(), ms=5, zorder=4)
        axis = "xyz"
        ax.set_xlabel(f"{axis[i]} [m]")
        ax.set_ylabel(f"{axis[j]} [m]")
        ax.set_title(name)
        ax.set_xlim(lo[i], hi[i])
        ax.set_ylim(lo[j], hi[j])
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, lw=0.4, alpha=0.5)
    axes[0, 1].legend(
        fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5),
        title="o start, \u25a1 end", title_fontsize=7,
    )  # fmt: skip
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_tracking_error(
    time: np.ndarray,
    errors: Mapping[str, np.ndarray],
    path: str | os.PathLike,
    *,
    joint_names: Mapping[str, Sequence[str]] | None = None,
    segments: Iterable[Segment | tuple[float, float, str]] = (),
) -> Path:
    """Tracking error over time [deg].

    Args:
        errors: Label -> error [rad], either ``(n,)`` (a summary such as the largest joint error
            of an arm), drawn as one line on top, or ``(n, k)`` per joint (``q_ref - q``),
            drawn as its norm on top and joint by joint in a panel of its own below.
        joint_names: Label -> joint names, for the legends of per-joint panels.
    """
    time = np.asarray(time, dtype=float)
    segments = as_segments(segments)
    errors = {label: np.asarray(e, dtype=float) for label, e in errors.items()}
    if not errors:
        raise RenderError("no tracking errors to plot")
    for label, err in errors.items():
        if err.ndim not in (1, 2) or err.shape[0] != len(time):
            raise RenderError(
                f"tracking error {label!r} has shape {err.shape}, which does not match "
                f"{len(time)} samples"
            )
    per_joint = [label for label, err in errors.items() if err.ndim == 2]
    fig, axes = _new_figure(1 + len(per_joint), 1, 8.0, 2.6 * (1 + len(per_joint)))
    ax_top = axes[0, 0]
    _shade_segments(ax_top, segments, True, time[0], time[-1])
    for label, err in errors.items():
        deg = np.degrees(err)
        if deg.ndim == 1:
            ax_top.plot(time, deg, lw=1.4, label=label)
        else:
            ax_top.plot(time, np.linalg.norm(deg, axis=1), lw=1.4, label=f"{label} (norm)")
    for row, label in enumerate(per_joint, start=1):
        ax = axes[row, 0]
        _shade_segments(ax, segments, False, time[0], time[-1])
        names = (joint_names or {}).get(label, ())
        deg = np.degrees(errors[label])
        for j in range(deg.shape[1]):
            name = _short(names[j], label) if j < len(names) else f"joint {j + 1}"
            ax.plot(time, deg[:, j], lw=1.0, label=name)
        ax.axhline(0.0, color="0.3", lw=0.6)
        ax.set_ylabel(f"{label}: error [deg]")
        ax.legend(fontsize=6, ncol=4, loc="best")
    ax_top.set_ylabel("tracking error [deg]")
    ax_top.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    for ax in axes[:, 0]:
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.set_xlim(time[0], time[-1])
    return _save(fig, path)


#: The columns of ``human_likeness.png``'s table: header, ``HumanLikeness`` field, format.
_MEASURES = (
    ("units", "movement_units", "{:d}"),
    ("norm. jerk", "normalized_jerk", "{:.1f}"),
    ("path [m]", "path_length_m", "{:.3f}"),
    ("straight [m]", "straight_distance_m", "{:.3f}"),
    ("peak/mean v", "peak_to_mean_speed", "{:.2f}"),
    ("peak v [m/s]", "peak_speed_m_s", "{:.2f}"),
    ("max joint [rad/s]", "max_joint_speed_rad_s", "{:.2f}"),
)


def plot_human_likeness(
    profiles: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
    measures: Mapping[str, Mapping[str, float | int | None]],
    path: str | os.PathLike,
) -> Path:
    """Each movement's palm speed, normalised (t / T, v / v_max), over the minimum-jerk
    profile of Flash and Hogan, one panel per group (e.g. movement type), and a table of the
    measures (see :mod:`aros_sim.metrics`).

    Args:
        profiles: Panel title -> (label -> (normalised time, normalised speed), ``(m,)`` each).
        measures: Label -> a ``HumanLikeness`` dict; the table's rows, in this order.
    """
    from matplotlib.figure import Figure

    from aros_sim.metrics import MINIMUM_JERK_NJ, MINIMUM_JERK_PEAK_TO_MEAN, minimum_jerk_speed

    panels = {title: curves for title, curves in profiles.items() if curves}
    if not panels:
        raise RenderError("no movements to plot")
    cols = min(2, len(panels))
    rows = -(-len(panels) // cols)
    table_rows = len(measures) + 2  # the header and the minimum-jerk row
    fig = Figure(figsize=(10.0, 3.2 * rows + 0.2 * table_rows), layout="constrained")
    grid = fig.add_gridspec(rows + 1, cols, height_ratios=[3.2] * rows + [0.2 * table_rows])
    s_ref = np.linspace(0.0, 1.0, 201)
    for k, (title, curves) in enumerate(panels.items()):
        ax = fig.add_subplot(grid[k // cols, k % cols])
        for (label, (s, v)), colour in zip(curves.items(), _colour_cycle(len(curves)),
                                           strict=True):
            ax.plot(s, v, lw=1.1, color=colour, label=label)
        ax.plot(s_ref, minimum_jerk_speed(s_ref), "k--", lw=1.6, label="minimum jerk")
        ax.set(xlim=(0.0, 1.0), ylim=(0.0, 1.05), title=title, xlabel="t / T",
               ylabel="palm speed v / v_max")
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(fontsize=6, loc="upper right")
    cells = [[label, *(_cell(m.get(key), fmt) for _, key, fmt in _MEASURES)]
             for label, m in measures.items()]
    cells.append(["minimum jerk", "1", f"{MINIMUM_JERK_NJ:.1f}", "", "",
                  f"{MINIMUM_JERK_PEAK_TO_MEAN:.3f}", "", ""])
    ax_table = fig.add_subplot(grid[rows, :])
    ax_table.axis("off")
    table = ax_table.table(cellText=cells, colLabels=["movement", *(h for h, _, _ in _MEASURES)],
                           loc="center", cellLoc="right")
    table.auto_set_font_size(False)
    table.set_fontsize(6.5)
    table.auto_set_column_width(list(range(len(_MEASURES) + 1)))
    return _save(fig, path)


def _cell(value: float | int | None, fmt: str) -> str:
    return "-" if value is None else fmt.format(value)


def _colour_cycle(n: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(k % cmap.N) for k in range(n)]


def write_plots(
    model: mujoco.MjModel,
    time: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    joint_names: Mapping[str, Sequence[str]],
    out_dir: str | os.PathLike,
    *,
    segments: Iterable[Segment | tuple[float, float, str]] = (),
    palm: Mapping[str, np.ndarray] | None = None,
    obstacles: Sequence[Obstacle] = (),
    tracking_error: Mapping[str, np.ndarray] | None = None,
) -> list[Path]:
    """Write all plots of a run into ``out_dir``.

    ``joints.png`` (whole run), ``joints_<k>_<label>.png`` (per movement), ``palm_path.png``
    (if ``palm``), ``tracking_error.png`` (if ``tracking_error``; see ``plot_tracking_error``).
    """
    out = Path(out_dir)
    segments = as_segments(segments)
    q, qd = arm_trajectories(model, qpos, qvel, joint_names)
    paths = [plot_joint_profiles(time, q, qd, joint_names, out / "joints.png", segments=segments)]
    paths += plot_movement_profiles(time, q, qd, joint_names, segments, out)
    if palm is not None:
        paths.append(plot_palm_paths(palm, out / "palm_path.png", obstacles=obstacles))
    if tracking_error is not None:
        paths.append(
            plot_tracking_error(
                time,
                tracking_error,
                out / "tracking_error.png",
                joint_names=joint_names,
                segments=segments,
            )  # fmt: skip
        )
    return paths
