"""Human-likeness of a movement, measured on the simulated palm path and joint speeds.

The one home of the smoothing, the peak rule and the jerk normalisation; ``result.json``
(:func:`attach_human_likeness`), the sweep and ``human_likeness.png`` all read them from here.
Everything is computed post hoc from the recording (``trajectory.npz``'s ``time``, ``palm``
and ``qvel``): the motion that physics produced, not the plan.

**Smoothing.** A window's palm path is resampled on a uniform grid (the median sample step),
continued past each end by point reflection (``p(t0 - u) = 2 p(t0) - p(t0 + u)``, which
keeps the velocity and the jerk at the ends instead of inventing a stop or borrowing the
neighbouring motion) and low-passed with a Gaussian of ``SMOOTHING_S`` = 15 ms (-3 dB at
8.8 Hz, near the 10 Hz low-pass usual for recorded human reaches). Velocity, acceleration
and jerk are central differences of the smoothed path. The filter lowers a minimum-jerk
reach's normalised jerk by 0.2 % (T = 2 s), 0.6 % (T = 1 s) or 2.4 % (T = 0.5 s) and its
peak speed by 0.04 %, 0.2 % or 0.7 %. The ~10 Hz ringing of the tracked arm seen at the
start of some returns home it damps by only a third (exp(-2 pi^2 sigma^2 f^2) = 0.64 at
10 Hz): that ringing is motion, and stays in the jerk.

**Peak rule (movement units).** The smoothed speed is padded with a zero before and after
the window (a window is taken as one movement from rest to rest), and every local maximum's
topographic prominence is measured: its height above the higher of the two lowest speeds
reached on either side before the speed rises above the peak again (or the padding). A peak
counts when its prominence is at least ``PEAK_PROMINENCE`` = 20 % of the window's largest
speed. Two reaches with a stop between count two; a tremor whose ripples rise less than 20 %
of the peak speed above the dips beside them adds none.

**Normalised jerk** (dimensionless, so paths of any length and duration compare):
``sqrt(0.5 * T^5 / L^2 * integral |d^3p/dt^3|^2 dt)`` with T the window's duration and L
its palm path length. A minimum-jerk straight reach, ``p = p0 + (p1 - p0)(10 s^3 - 15 s^4 +
6 s^5)``, has jerk ``60 L / T^3 (1 - 6 s + 6 s^2)`` and ``integral = 720 L^2 / T^5``: sqrt(360)
= 18.97, whatever its length and duration. Larger is less smooth.

The other measures: the palm path length (sum of the raw samples' steps), the straight
distance between the window's end points, the peak (smoothed) and mean (L / T) palm speed
and their ratio (1.875 for minimum jerk), and the largest absolute joint speed of the arm.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from aros_sim import names
from aros_sim.errors import ArosError

SMOOTHING_S = 0.015  #: sigma of the Gaussian low-pass on the palm path [s]
PEAK_PROMINENCE = 0.2  #: a speed peak counts from this fraction of the window's top speed
MIN_PATH_M = 1e-3  #: a shorter palm path has no normalised jerk (it is about 0 / 0) [m]
MIN_SAMPLES = 5  #: fewer samples in a window: only length and distance are measured
MINIMUM_JERK_NJ = math.sqrt(360.0)  #: a minimum-jerk straight reach's normalised jerk
MINIMUM_JERK_PEAK_TO_MEAN = 1.875  #: its peak / mean speed


@dataclass(frozen=True)
class HumanLikeness:
    """The measures of one window of a movement (None where undefined: no motion)."""

    t_start: float  #: window start [s]
    t_end: float  #: window end [s]
    movement_units: int  #: palm speed peaks that pass the peak rule
    normalized_jerk: float | None  #: sqrt(0.5 T^5 / L^2 int |jerk|^2 dt), dimensionless
    path_length_m: float  #: palm path length [m]
    straight_distance_m: float  #: distance between the palm's first and last position [m]
    peak_speed_m_s: float | None  #: largest smoothed palm speed [m/s]
    mean_speed_m_s: float | None  #: path length / duration [m/s]
    peak_to_mean_speed: float | None  #: 1.875 for a minimum-jerk reach
    max_joint_speed_rad_s: float | None  #: largest |joint speed| of the arm [rad/s]

    def to_dict(self) -> dict:
        return asdict(self)


#: The measures proper (the fields of HumanLikeness other than its window).
MEASURES = tuple(f for f in HumanLikeness.__dataclass_fields__ if f not in ("t_start", "t_end"))


@dataclass(frozen=True)
class SmoothedPath:
    """A palm path on a uniform grid, smoothed, with its derivatives (see the module doc)."""

    time: np.ndarray  #: (m,) [s]
    velocity: np.ndarray  #: (m, 3) [m/s]
    jerk: np.ndarray  #: (m, 3) [m/s^3]

    @property
    def speed(self) -> np.ndarray:
        return np.linalg.norm(self.velocity, axis=1)


def smooth_path(time: np.ndarray, position: np.ndarray,
                smoothing_s: float = SMOOTHING_S) -> SmoothedPath:
    """The smoothed path and its derivatives over ``time[0]..time[-1]`` (>= 2 samples)."""
    time = np.asarray(time, dtype=float)
    position = np.asarray(position, dtype=float)
    h = float(np.median(np.diff(time)))
    n = max(2, int(round((time[-1] - time[0]) / h)) + 1)
    grid = np.linspace(time[0], time[-1], n)
    h = (grid[-1] - grid[0]) / (n - 1)
    p = np.column_stack([np.interp(grid, time, position[:, k]) for k in range(3)])
    radius = int(math.ceil(4.0 * smoothing_s / h)) if smoothing_s > 0 else 0
    pad = radius + 3  # the kernel's reach, and three samples for the three differences
    head = 2.0 * p[0] - p[np.clip(np.arange(pad, 0, -1), 0, n - 1)]
    tail = 2.0 * p[-1] - p[np.clip(np.arange(n - 2, n - 2 - pad, -1), 0, n - 1)]
    padded = np.concatenate([head, p, tail])
    if radius:
        u = np.arange(-radius, radius + 1) * h
        kernel = np.exp(-0.5 * (u / smoothing_s) ** 2)
        padded = np.column_stack([np.convolve(padded[:, k], kernel / kernel.sum(), "valid")
                                  for k in range(3)])  # 3 samples beyond each end remain
    v = np.gradient(padded, h, axis=0)
    jerk = np.gradient(np.gradient(v, h, axis=0), h, axis=0)
    return SmoothedPath(grid, v[3:3 + n], jerk[3:3 + n])


def prominences(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the local maxima of ``values`` (the first sample of a plateau) and their
    topographic prominence, with the ends of ``values`` as the walls of the walk."""
    x = np.asarray(values, dtype=float)
    inner = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    prom = np.empty(len(inner))
    for k, i in enumerate(inner):
        left = x[:i][::-1]
        higher = np.flatnonzero(left > x[i])
        low_left = left[: higher[0] if higher.size else None].min()
        right = x[i + 1:]
        higher = np.flatnonzero(right > x[i])
        low_right = right[: higher[0] if higher.size else None].min()
        prom[k] = x[i] - max(low_left, low_right)
    return inner, prom


def movement_units(speed: np.ndarray, fraction: float = PEAK_PROMINENCE) -> int:
    """Speed peaks standing out by at least ``fraction`` of the top speed (module doc)."""
    speed = np.asarray(speed, dtype=float)
    top = float(speed.max(initial=0.0))
    if top <= 0.0:
        return 0
    _, prom = prominences(np.concatenate([[0.0], speed, [0.0]]))
    return int(np.sum(prom >= fraction * top))


def path_metrics(time: np.ndarray, position: np.ndarray, joint_speed: np.ndarray | None = None,
                 smoothing_s: float = SMOOTHING_S) -> HumanLikeness:
    """The measures of one sampled palm path: ``time`` (n,) [s], ``position`` (n, 3) [m] and,
    optionally, the arm's joint speeds ``joint_speed`` (n, k) [rad/s]."""
    time = np.asarray(time, dtype=float)
    position = np.asarray(position, dtype=float)
    if len(time) == 0 or position.shape != (len(time), 3):
        raise ArosError(f"a palm path needs n >= 1 times and (n, 3) positions; got "
                        f"{len(time)} times and positions of shape {position.shape}")
    length = float(np.sum(np.linalg.norm(np.diff(position, axis=0), axis=1)))
    distance = float(np.linalg.norm(position[-1] - position[0]))
    qd = None if joint_speed is None or not len(joint_speed) else float(
        np.abs(joint_speed).max())
    duration = float(time[-1] - time[0])
    units, nj, peak, mean = 0, None, None, None
    if len(time) >= MIN_SAMPLES and duration > 0:
        path = smooth_path(time, position, smoothing_s)
        speed = path.speed
        units = movement_units(speed)
        peak, mean = float(speed.max()), length / duration
        if length >= MIN_PATH_M:
            jerk2 = np.sum(path.jerk**2, axis=1)
            integral = float(np.trapezoid(jerk2, path.time))
            nj = math.sqrt(0.5 * duration**5 / length**2 * integral)
    return HumanLikeness(
        t_start=float(time[0]), t_end=float(time[-1]), movement_units=units,
        normalized_jerk=nj, path_length_m=length, straight_distance_m=distance,
        peak_speed_m_s=peak, mean_speed_m_s=mean,
        peak_to_mean_speed=peak / mean if peak is not None and mean else None,
        max_joint_speed_rad_s=qd)


def window_metrics(time: np.ndarray, palm: np.ndarray, joint_speed: np.ndarray | None,
                   t_start: float, t_end: float) -> HumanLikeness:
    """:func:`path_metrics` of the samples in ``[t_start, t_end]`` of a recording."""
    time = np.asarray(time)
    sel = _window(time, t_start, t_end)
    if not sel.size:  # a window between two samples: the nearest one
        sel = np.array([int(np.argmin(np.abs(time - t_start)))])
    qd = None if joint_speed is None else np.asarray(joint_speed)[sel]
    return path_metrics(time[sel], np.asarray(palm)[sel], qd)


def _window(time: np.ndarray, t_start: float, t_end: float) -> np.ndarray:
    """Indices of the samples in ``[t_start, t_end]`` (recorded times carry round-off)."""
    return np.flatnonzero((time >= t_start - 1e-9) & (time <= t_end + 1e-9))


def movement_windows(movement: Mapping) -> list[tuple[str, float, float]]:
    """The windows of a movement from its ``result.json`` entry: the movement's motion
    (``t_start`` to ``t_motion_end``, the planned motion without the grip's closing and the
    settling after it; ``t_end`` where there is no ``t_motion_end``), named ``"movement"``,
    then each of its ``phases`` (``name``, ``t_start``, ``t_end``) where the entry has them."""
    end = movement.get("t_motion_end")
    windows = [("movement", float(movement["t_start"]),
                float(end if end is not None else movement["t_end"]))]
    for phase in movement.get("phases") or ():
        windows.append((str(phase["name"]), float(phase["t_start"]), float(phase["t_end"])))
    return windows


def attach_human_likeness(movements: Sequence[dict], recording: Mapping[str, np.ndarray],
                          arm_dofs: Mapping[str, np.ndarray],
                          sides: Sequence[str] = names.SIDES) -> None:
    """Add ``human_likeness`` (a :class:`HumanLikeness` dict) to each movement dict and to
    each dict of its ``phases``, in place.

    Args:
        movements: ``result.json``'s movement dicts (``arm``, ``t_start``, ``t_end``, and
            optionally ``t_motion_end`` and ``phases``).
        recording: ``time`` (n,), ``palm`` (n, 2, 3) in ``sides`` order, ``qvel`` (n, nv).
        arm_dofs: arm -> the dof addresses of its joints in ``qvel``.
        sides: the arms in the order of ``palm``'s second axis.
    """
    time, palm, qvel = recording["time"], recording["palm"], recording["qvel"]
    if not len(time):
        return
    for m in movements:
        if m["arm"] not in sides:  # skipped before its arm was chosen: nothing ran
            continue
        column = list(sides).index(m["arm"])
        joint_speed = qvel[:, np.asarray(arm_dofs[m["arm"]])]
        targets = [m, *(m.get("phases") or ())]
        for target, (_, t0, t1) in zip(targets, movement_windows(m), strict=True):
            target["human_likeness"] = window_metrics(time, palm[:, column], joint_speed,
                                                      t0, t1).to_dict()


def normalised_speed(time: np.ndarray, palm: np.ndarray, t_start: float,
                     t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """A window's smoothed palm speed against normalised time: (t - t0) / T and v / v_max."""
    time = np.asarray(time)
    sel = _window(time, t_start, t_end)
    if sel.size < MIN_SAMPLES:
        return np.zeros(0), np.zeros(0)
    path = smooth_path(time[sel], np.asarray(palm)[sel])
    speed = path.speed
    top = speed.max()
    s = (path.time - path.time[0]) / max(path.time[-1] - path.time[0], 1e-12)
    return s, speed / top if top > 0 else speed


def minimum_jerk_speed(s: np.ndarray) -> np.ndarray:
    """Flash and Hogan's minimum-jerk speed profile, v / v_max = 30 s^2 (1 - s)^2 / 1.875."""
    s = np.asarray(s, dtype=float)
    return 30.0 * s**2 * (1.0 - s) ** 2 / 1.875
