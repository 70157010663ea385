"""What a movement aims at: a palm target, a grasp, a held object, a placement."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from planners.closure import GRIPS
from planners.errors import InvalidInputError
from planners.kinematics import name_to_id

E_X = np.array([1.0, 0.0, 0.0])
E_Z = np.array([0.0, 0.0, 1.0])


def _unit(name: str, v: np.ndarray | None) -> np.ndarray | None:
    if v is None:
        return None
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    if v.shape != (3,) or not np.isfinite(n) or n < 1e-9:
        raise InvalidInputError(f"{name} = {v.tolist()} is not a finite non-zero 3-vector")
    return v / n


def _finite(name: str, v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InvalidInputError(f"{name} = {np.ravel(v).tolist()} is not a finite 3-vector")
    return v


@dataclass(frozen=True)
class PalmTarget:
    """Where the hand must be at the end of a movement (world frame, metres).

    The palm-frame point ``point`` must reach ``position``; the palm-frame axis
    ``approach_palm`` must point along ``approach``; optionally ``x_axis_palm`` along
    ``x_axis``. For a grasp these are the palm centre, its z and x axes.
    """

    position: np.ndarray
    approach: np.ndarray
    x_axis: np.ndarray | None = None
    point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    approach_palm: np.ndarray = field(default_factory=lambda: E_Z.copy())
    x_axis_palm: np.ndarray = field(default_factory=lambda: E_X.copy())

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _finite("target position", self.position))
        object.__setattr__(self, "approach", _unit("approach", self.approach))
        object.__setattr__(self, "x_axis", _unit("x_axis", self.x_axis))
        object.__setattr__(self, "approach_palm", _unit("approach_palm", self.approach_palm))
        object.__setattr__(self, "x_axis_palm", _unit("x_axis_palm", self.x_axis_palm))


@dataclass(frozen=True)
class Grasp:
    """One way to grasp an object.

    Attributes:
        centre: The point the fingers close on [m] (on the approach axis).
        approach: Palm z axis at the grasp (unit, world).
        radius: Half the object's width across the closing direction [m] (a jaw closes to
            ``2 radius``).
        grip: ``"precision"`` (fingertips) or ``"full"`` (wrap).
        x_axis: Palm x axis (unit, world), or None to leave the rotation about the
            approach axis free. (The fingers close along the palm y axis.)
    """

    centre: np.ndarray
    approach: np.ndarray
    radius: float
    grip: str = "precision"
    x_axis: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _finite("grasp centre", self.centre))
        object.__setattr__(self, "approach", _unit("approach", self.approach))
        object.__setattr__(self, "x_axis", _unit("x_axis", self.x_axis))
        if self.grip not in GRIPS:
            raise InvalidInputError(f"grip {self.grip!r} is unknown. Available: "
                                    f"{', '.join(GRIPS)}")
        if not (self.radius > 0 and np.isfinite(self.radius)):
            raise InvalidInputError(f"grasp radius {self.radius!r} m must be positive")


@dataclass(frozen=True)
class HeldObject:
    """An object rigidly held by the hand.

    Attributes:
        body: Its body name.
        position: Its frame origin in the palm frame [m].
        rotation: Its frame axes in the palm frame, 3x3.
        spheres: Spheres that stand for it in its own frame, rows ``(x, y, z, r)`` [m].
        finger: Finger variable locked on it [rad] (a parallel-jaw gripper's jaw [m]).
        spread: Spread variable [rad] (BarrettHand-like hands only).
    """

    body: str
    position: np.ndarray
    rotation: np.ndarray
    spheres: np.ndarray
    finger: float
    spread: float = 0.0

    def palm_spheres(self) -> np.ndarray:
        """The spheres in the palm frame, flattened ``[c1, r1, c2, r2, ...]``."""
        sp = np.atleast_2d(self.spheres)
        centres = self.position + sp[:, :3] @ self.rotation.T
        return np.hstack([centres, sp[:, 3:4]]).ravel()

    @classmethod
    def from_data(cls, model: mujoco.MjModel, data: mujoco.MjData, body: str, palm_site: str,
                  spheres: np.ndarray | float, finger: float, spread: float = 0.0
                  ) -> HeldObject:
        """The held object as it is now in ``data`` (kinematics must be current);
        ``spheres`` in its frame, rows ``(x, y, z, r)`` (see :func:`disc_spheres`), or one
        radius [m] for a single sphere at its origin."""
        b = name_to_id(model, mujoco.mjtObj.mjOBJ_BODY, "body", body)
        s = name_to_id(model, mujoco.mjtObj.mjOBJ_SITE, "site", palm_site)
        rp = data.site_xmat[s].reshape(3, 3)
        sp = np.asarray(spheres, dtype=float)
        if sp.ndim == 0:
            sp = np.array([[0.0, 0.0, 0.0, float(sp)]])
        if sp.ndim != 2 or sp.shape[1] != 4 or not np.all(np.isfinite(sp)):
            raise InvalidInputError(f"held-object spheres must be rows (x, y, z, r); got "
                                    f"shape {sp.shape}")
        return cls(body, rp.T @ (data.xpos[b] - data.site_xpos[s]),
                   rp.T @ data.xmat[b].reshape(3, 3), sp, finger, spread)


def disc_spheres(radius: float, thickness: float, count: int = 8) -> np.ndarray:
    """Spheres covering a disc (axis z) of ``radius`` and ``thickness`` [m]: a ring of
    ``count`` spheres at ``radius - thickness / 2`` whose radius reaches the rim's edges
    and half way to their neighbours, and one sphere at the centre (for a ring of
    ``count >= 6`` it covers the hub)."""
    rs = thickness / 2
    ring = radius - rs
    gap = ring * np.sin(np.pi / count)
    r = float(np.sqrt(2 * rs**2 + gap**2))
    ang = 2 * np.pi * np.arange(count) / count
    rows = [(ring * np.cos(a), ring * np.sin(a), 0.0, r) for a in ang]
    rows.append((0.0, 0.0, 0.0, max(r, ring - r)))
    return np.array(rows)


@dataclass(frozen=True)
class Placement:
    """Where a held object goes.

    Attributes:
        position: The object's frame origin at the end of the insertion [m].
        rotation: The object's frame axes at the end of the insertion (columns), 3x3.
        direction: Insertion direction (unit, world); the approach pose is
            ``approach_distance`` behind the insertion pose, against this direction.
        symmetric: The object may turn freely about its z axis (wheels, nuts, columns).
    """

    position: np.ndarray
    rotation: np.ndarray
    direction: np.ndarray
    symmetric: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _finite("placement position", self.position))
        object.__setattr__(self, "direction", _unit("insertion direction", self.direction))
        rot = np.asarray(self.rotation, dtype=float)
        if rot.shape != (3, 3) or not np.all(np.isfinite(rot)):
            raise InvalidInputError("placement rotation must be a finite 3x3 matrix")

    def palm_targets(self, held: HeldObject, distance: float) -> tuple[PalmTarget, PalmTarget]:
        """Palm targets that put ``held`` (at its pose in the palm) at the insertion pose
        and at the approach pose ``distance`` [m] behind it along the insertion line."""
        rot = np.asarray(self.rotation, dtype=float)
        common = dict(approach=rot[:, 2], point=held.position,
                      approach_palm=held.rotation[:, 2])
        if not self.symmetric:
            common.update(x_axis=rot[:, 0], x_axis_palm=held.rotation[:, 0])
        return (PalmTarget(self.position, **common),
                PalmTarget(self.position - distance * self.direction, **common))

    @classmethod
    def from_site(cls, model: mujoco.MjModel, data: mujoco.MjData, site: str,
                  direction: np.ndarray | None = None, symmetric: bool = True) -> Placement:
        """Place the object's frame on a site; insertion along ``-site z`` by default."""
        s = name_to_id(model, mujoco.mjtObj.mjOBJ_SITE, "site", site)
        rot = data.site_xmat[s].reshape(3, 3).copy()
        return cls(data.site_xpos[s].copy(), rot, -rot[:, 2] if direction is None
                   else direction, symmetric)
