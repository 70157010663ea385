"""Moving obstacles: spheres that follow a known motion (e.g. another arm's planned body).

A :class:`MovingSpheres` holds sphere centres at increasing times, measured from the start
of the movement being planned; between its rows the centres are interpolated linearly,
outside them they stay at the first or last row. The NLPs see it through the sphere
obstacles it is at one time (:meth:`MovingSpheres.obstacles`, the same ``"sphere"``
:class:`~planners.obstacles.Obstacle` as a static one): Pa at the time its phase ends, Pb
at each interior sample time t_i (:class:`SphereSamples`, per-sample obstacle parameters).
Units: metres, seconds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planners.errors import InvalidInputError
from planners.obstacles import N_PARAMS, Obstacle


def _array(name: str, what: str, value: object, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (None: any length), read-only."""
    a = np.array(value, dtype=float)
    ok = a.ndim == len(shape) and all(s is None or n == s for n, s in
                                      zip(a.shape, shape, strict=True))
    if not ok:
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise InvalidInputError(f"moving spheres {name!r}: {what} has shape {a.shape}, "
                                f"expected {want}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"moving spheres {name!r}: {what} holds NaN or inf")
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class MovingSpheres:
    """Spheres moving along a known motion (another arm's body model along its plan).

    Attributes:
        name: Label (e.g. the other arm's name).
        times: Increasing sample times, shape (K,) [s], measured from the start of the
            movement being planned (its q0 is at t = 0).
        centres: Sphere centres at those times, world frame, shape (K, S, 3) [m].
        radii: Sphere radii, shape (S,) [m].
        geoms: Model geom ids the spheres stand for (for a verification).
    """

    name: str
    times: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    geoms: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        times = _array(self.name, "times", self.times, (None,))
        if times.size == 0:
            raise InvalidInputError(f"moving spheres {self.name!r}: no sample times")
        if np.any(np.diff(times) <= 0):
            k = int(np.flatnonzero(np.diff(times) <= 0)[0])
            raise InvalidInputError(
                f"moving spheres {self.name!r}: times must increase strictly; "
                f"times[{k}] = {times[k]} s, times[{k + 1}] = {times[k + 1]} s")
        radii = _array(self.name, "radii", self.radii, (None,))
        if radii.size == 0 or np.any(radii < 0):
            raise InvalidInputError(f"moving spheres {self.name!r}: radii = "
                                    f"{radii.tolist()} must be one or more values >= 0 m")
        centres = _array(self.name, "centres", self.centres, (times.size, radii.size, 3))
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "geoms", tuple(int(g) for g in self.geoms))

    @property
    def n(self) -> int:
        """Number of spheres S."""
        return self.radii.size

    @property
    def end(self) -> float:
        """The last sample time [s] (beyond it the spheres stay where they are then)."""
        return float(self.times[-1])

    def at(self, t: float | np.ndarray) -> np.ndarray:
        """Centres at time(s) ``t`` [s]: (S, 3) for a scalar, (len(t), S, 3) for an array;
        linear interpolation, clamped to the first / last row outside the sample times."""
        t_arr = np.asarray(t, dtype=float)
        if t_arr.ndim > 1 or not np.all(np.isfinite(t_arr)):
            raise InvalidInputError(f"moving spheres {self.name!r}: t = {t_arr.tolist()} must "
                                    "be a finite time or a 1-D array of them [s]")
        tt = np.clip(np.atleast_1d(t_arr), self.times[0], self.times[-1])
        if self.times.size == 1:
            out = np.repeat(self.centres, tt.size, axis=0)
        else:
            k = np.clip(np.searchsorted(self.times, tt, side="right") - 1, 0,
                        self.times.size - 2)
            w = ((tt - self.times[k]) / (self.times[k + 1] - self.times[k]))[:, None, None]
            out = (1 - w) * self.centres[k] + w * self.centres[k + 1]
        return out[0] if t_arr.ndim == 0 else out

    def obstacles(self, t: float) -> list[Obstacle]:
        """The spheres at time ``t`` [s] as sphere obstacles, named ``name[j]``."""
        return [Obstacle(f"{self.name}[{j}]", "sphere", c, np.eye(3), np.full(3, r),
                         self.geoms)
                for j, (c, r) in enumerate(zip(self.at(float(t)), self.radii, strict=True))]


def obstacles_at(moving: Sequence[MovingSpheres], t: float) -> list[Obstacle]:
    """Every moving sphere at time ``t`` [s] as a sphere obstacle."""
    return [o for m in moving for o in m.obstacles(t)]


@dataclass(frozen=True)
class SphereSamples:
    """Moving spheres at the sample times of one problem (e.g. Pb's interior t_i).

    Attributes:
        centres: Centres, shape (samples, M, 3) [m] (all the moving sets' spheres, in order).
        radii: Radii, shape (M,) [m].
    """

    centres: np.ndarray
    radii: np.ndarray

    @classmethod
    def of(cls, moving: Sequence[MovingSpheres], times: np.ndarray) -> SphereSamples | None:
        """The spheres of ``moving`` at ``times`` [s]; None when there are none."""
        if not moving:
            return None
        times = np.asarray(times, dtype=float)
        return cls(np.concatenate([m.at(times) for m in moving], axis=1),
                   np.concatenate([m.radii for m in moving]))

    @property
    def n(self) -> int:
        """Number of spheres M."""
        return self.radii.size

    def packed(self) -> np.ndarray:
        """Per sample, ``[c1, r1, c2, r2, ...]``, flattened, shape (samples * M * 4,)."""
        r = np.broadcast_to(self.radii[None, :, None], (*self.centres.shape[:2], 1))
        return np.concatenate([self.centres, r], axis=2).ravel()

    def params(self) -> np.ndarray:
        """Sphere-obstacle parameters (:meth:`Obstacle.params`) per sample and sphere,
        shape (samples, M, 15)."""
        s, m = self.centres.shape[:2]
        out = np.empty((s, m, N_PARAMS))
        out[..., 0:3] = self.centres
        out[..., 3:12] = np.eye(3).ravel()
        out[..., 12:15] = self.radii[None, :, None]
        return out

    def distances(self, points: np.ndarray) -> np.ndarray:
        """Distances from ``points`` (samples, k, 3) to the spheres' surfaces, shape
        (samples, M, k) [m] (negative inside)."""
        diff = np.asarray(points)[:, None, :, :] - self.centres[:, :, None, :]
        return np.linalg.norm(diff, axis=-1) - self.radii[None, :, None]
