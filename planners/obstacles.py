"""Obstacles: scene geoms as smooth implicit constraints, conservative against the geom.

An :class:`Obstacle` is a primitive with a pose and half sizes; its pose and sizes are NLP
parameters, so moving objects does not rebuild a solver. For a sphere of radius ``r`` at
``p`` (local coordinates ``y = R^T (p - c)``), the constraint ``g(p, r) >= 0`` implies that
the sphere does not touch the primitive:

- box (half sizes h): ``smoothmax_i(+-y_i - (h_i + r)) >= 0``, where the smooth maximum
  (log-sum-exp minus ``ln(n)/k``) never exceeds the true maximum: the sphere centre is
  outside the box grown by r along each axis, which contains the box grown by r,
- cylinder (radius R, half length H, axis z): ``smoothmax(rho - (R + r), +-z - (H + r))``,
- capsule: as the cylinder of radius R and half length H + R that contains it,
- sphere: ``|y| >= R + r``; ellipsoid (semi-axes a): ``|| y / (a + k) ||_2 >= 1`` with
  ``k = r max(a)/min(a)`` (contains the ellipsoid grown by r),
- plane (the geom's z normal): ``y_z >= r``,
- anything else (meshes, height fields): its bounding box (``geom_aabb``).

Units: metres (sphere and ellipsoid constraints are scaled distances).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import mujoco
import numpy as np

from planners.errors import InvalidInputError
from planners.kinematics import name_to_id

KINDS = ("box", "cylinder", "sphere", "ellipsoid", "plane")
N_PARAMS = 15  # centre (3), rotation row-major (9), half sizes (3)


@dataclass(frozen=True)
class Obstacle:
    """A primitive obstacle in the world frame.

    Attributes:
        name: Label (geom or body name).
        kind: One of :data:`KINDS`.
        position: Centre [m], shape (3,).
        rotation: Orientation (columns = primitive axes in world), 3x3.
        half_sizes: Box half sizes; cylinder (R, R, H); sphere (R, R, R); ellipsoid semi-axes
            [m].
        geoms: Model geom ids it stands for (used by the verification).
    """

    name: str
    kind: str
    position: np.ndarray
    rotation: np.ndarray
    half_sizes: np.ndarray
    geoms: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InvalidInputError(f"obstacle kind {self.kind!r} is unknown. "
                                    f"Available: {', '.join(KINDS)}")
        vals = np.concatenate([np.ravel(self.position), np.ravel(self.rotation),
                               np.ravel(self.half_sizes)])
        if vals.shape != (N_PARAMS,) or not np.all(np.isfinite(vals)):
            raise InvalidInputError(f"obstacle {self.name!r} has a NaN or misshapen pose/size")

    def params(self) -> np.ndarray:
        """The obstacle's NLP parameters, shape (15,)."""
        return np.concatenate([self.position, np.ravel(self.rotation), self.half_sizes])


def grown(obstacle: Obstacle, by: float) -> Obstacle:
    """``obstacle`` grown by ``by`` [m] on every side (a plane: moved along its normal)."""
    if obstacle.kind == "plane":
        return replace(obstacle, position=obstacle.position + by * obstacle.rotation[:, 2])
    return replace(obstacle, half_sizes=obstacle.half_sizes + by)


def _geom_primitive(model: mujoco.MjModel, g: int) -> tuple[str, np.ndarray, np.ndarray]:
    """Kind, local offset (in the geom frame) and half sizes of geom ``g``."""
    t = int(model.geom_type[g])
    s = model.geom_size[g]
    zero = np.zeros(3)
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return "box", zero, s.copy()
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return "cylinder", zero, np.array([s[0], s[0], s[1]])
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return "cylinder", zero, np.array([s[0], s[0], s[1] + s[0]])
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        return "sphere", zero, np.full(3, s[0])
    if t == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return "ellipsoid", zero, s.copy()
    if t == mujoco.mjtGeom.mjGEOM_PLANE:
        return "plane", zero, np.ones(3)
    aabb = model.geom_aabb[g]
    return "box", aabb[:3].copy(), aabb[3:].copy()


def from_geom(model: mujoco.MjModel, data: mujoco.MjData, geom: int | str) -> Obstacle:
    """The obstacle for one geom (by id or name) at its pose in ``data``.

    ``data`` must hold current kinematics (``mj_kinematics`` or a step has run).
    """
    g = geom if isinstance(geom, int) else name_to_id(model, mujoco.mjtObj.mjOBJ_GEOM,
                                                       "geom", geom)
    kind, off, half = _geom_primitive(model, g)
    rot = data.geom_xmat[g].reshape(3, 3).copy()
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
    return Obstacle(name, kind, data.geom_xpos[g] + rot @ off, rot, half, (g,))


def subtree_bodies(model: mujoco.MjModel, root: int) -> set[int]:
    """``root`` and all its descendants."""
    out = {root}
    for b in range(root + 1, model.nbody):  # parents come before children
        if int(model.body_parentid[b]) in out:
            out.add(b)
    return out


def geoms_of(model: mujoco.MjModel, bodies: set[int]) -> list[int]:
    """The geoms of ``bodies`` that take part in collisions (contype or conaffinity set)."""
    return [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in bodies
            and (model.geom_contype[g] or model.geom_conaffinity[g])]


def colliding_geoms(model: mujoco.MjModel, body: int, subtree: bool = False) -> list[int]:
    """Geoms of ``body`` (and its subtree) that take part in collisions."""
    return geoms_of(model, subtree_bodies(model, body) if subtree else {body})


def from_body(model: mujoco.MjModel, data: mujoco.MjData, body: int | str,
              merge: bool = True, subtree: bool = False) -> list[Obstacle]:
    """Obstacles for a body's colliding geoms at their poses in ``data``.

    Args:
        merge: Stand for all geoms by one box, aligned with the body frame, that bounds them
            (a body with a single geom keeps its own primitive).
        subtree: Include the geoms of the body's descendants.
    """
    b = body if isinstance(body, int) else name_to_id(model, mujoco.mjtObj.mjOBJ_BODY,
                                                       "body", body)
    geoms = colliding_geoms(model, b, subtree)
    if not geoms:
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
        raise InvalidInputError(f"body {name!r} has no colliding geoms")
    if not merge or len(geoms) == 1:
        return [from_geom(model, data, g) for g in geoms]
    rot = data.xmat[b].reshape(3, 3)
    corners = []
    for g in geoms:
        aabb = model.geom_aabb[g]
        grot = data.geom_xmat[g].reshape(3, 3)
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    local = aabb[:3] + aabb[3:] * np.array([sx, sy, sz])
                    corners.append(rot.T @ (data.geom_xpos[g] + grot @ local - data.xpos[b]))
    corners = np.array(corners)
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
    return [Obstacle(name, "box", data.xpos[b] + rot @ ((lo + hi) / 2), rot.copy(),
                     (hi - lo) / 2, tuple(geoms))]


def from_names(model: mujoco.MjModel, data: mujoco.MjData, names: Iterable[str],
               merge: bool = True) -> list[Obstacle]:
    """Obstacles for names that are geoms or bodies (bodies: see :func:`from_body`)."""
    out: list[Obstacle] = []
    for n in names:
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) >= 0:
            out.append(from_geom(model, data, n))
        else:
            out.extend(from_body(model, data, n, merge=merge))
    return out


def _smooth_max(values: Any, k: float) -> Any:
    """``max + log(sum exp(k (v - max))) / k - log(n) / k``: never above the true max."""
    m = values[0]
    for i in range(1, values.shape[0]):
        m = ca.fmax(m, values[i])
    n = values.shape[0]
    return m + (ca.log(ca.sum1(ca.exp(k * (values - m)))) - np.log(n)) / k


def implicit(kind: str, params: Any, points: Any, radii: Sequence[Any], exponent: float) -> Any:
    """Constraint values ``g >= 0`` (one per point) for spheres against one obstacle.

    Boxes and cylinders use a smooth maximum of their face distances (sharpness
    ``exponent`` [1/m], conservative by ``ln(#faces) / exponent`` m at most); spheres and
    ellipsoids a scaled distance; planes the signed height above the plane [m].

    Args:
        kind: Obstacle kind (fixes the expression's structure).
        params: Obstacle parameters (15,), symbolic or numeric.
        points: Sphere centres, 3 x k (world) [m].
        radii: Sphere radii, length k [m] (may be symbolic).
        exponent: Sharpness of the smooth maximum [1/m].
    """
    c, rot, half = params[0:3], ca.reshape(params[3:12], 3, 3).T, params[12:15]
    out = []
    for k in range(points.shape[1]):
        y = rot.T @ (points[:, k] - c)
        r = radii[k]
        if kind == "box":
            a = half + r
            g = _smooth_max(ca.vertcat(y - a, -y - a), exponent)
        elif kind == "cylinder":
            rho = ca.sqrt(y[0] ** 2 + y[1] ** 2 + 1e-8) - 1e-4
            a = half[2] + r
            g = _smooth_max(ca.vertcat(rho - half[0] - r, y[2] - a, -y[2] - a), exponent)
        elif kind == "sphere":
            g = ca.norm_2(y) / (half[0] + r) - 1
        elif kind == "ellipsoid":
            grow = r * ca.mmax(half) / ca.mmin(half)
            g = ca.norm_2(y / (half + grow)) - 1
        else:  # plane
            g = y[2] - r
        out.append(g)
    return ca.vertcat(*out)


def _smooth_max_values(values: np.ndarray, k: float) -> np.ndarray:
    """:func:`_smooth_max` over the last axis, in numpy."""
    m = values.max(axis=-1)
    n = values.shape[-1]
    return m + (np.log(np.exp(k * (values - m[..., None])).sum(axis=-1)) - np.log(n)) / k


def implicit_values(kind: str, params: np.ndarray, points: np.ndarray, radii: np.ndarray,
                    exponent: float) -> np.ndarray:
    """:func:`implicit` in numpy, vectorised: the same constraint values for obstacles of
    one kind (``params`` (m, 15)) against spheres (``points`` (k, 3) [m], ``radii`` (k,)
    [m]), shape (m, k)."""
    params = np.atleast_2d(params)
    c, half = params[:, None, 0:3], params[:, None, 12:15]
    rot = params[:, 3:12].reshape(-1, 3, 3)  # row-major, as Obstacle.params packs it
    y = np.einsum("mkj,mji->mki", np.asarray(points)[None] - c, rot)  # R^T (p - c)
    r = np.asarray(radii, dtype=float)[None, :]
    if kind == "box":
        a = half + r[..., None]
        return _smooth_max_values(np.concatenate([y - a, -y - a], axis=-1), exponent)
    if kind == "cylinder":
        rho = np.sqrt(y[..., 0] ** 2 + y[..., 1] ** 2 + 1e-8) - 1e-4
        a = half[..., 2] + r
        return _smooth_max_values(np.stack([rho - half[..., 0] - r, y[..., 2] - a,
                                            -y[..., 2] - a], axis=-1), exponent)
    if kind == "sphere":
        return np.linalg.norm(y, axis=-1) / (half[..., 0] + r) - 1
    if kind == "ellipsoid":
        grow = r[..., None] * half.max(axis=-1, keepdims=True) / half.min(axis=-1,
                                                                         keepdims=True)
        return np.linalg.norm(y / (half + grow), axis=-1) - 1
    return y[..., 2] - r  # plane


def softmin_values(values: np.ndarray, sharpness: float) -> float:
    """:func:`softmin` of a 1-D array, in numpy (``sharpness <= 0``: the true minimum)."""
    values = np.asarray(values, dtype=float)
    m = float(values.min())
    if sharpness <= 0 or values.size <= 1:
        return m
    return m - float(np.log(np.exp(-sharpness * (values - m)).sum())) / sharpness


def obstacle_distance_bound(obstacle: Obstacle, point: np.ndarray) -> float:
    """A lower bound on the distance from ``point`` to ``obstacle`` [m] (0 inside)."""
    y = obstacle.rotation.T @ (np.asarray(point) - obstacle.position)
    if obstacle.kind == "plane":
        return float(max(y[2], 0.0))
    return float(np.linalg.norm(np.maximum(np.abs(y) - obstacle.half_sizes, 0.0)))


def distance_lower_bounds(obstacle: Obstacle, points: np.ndarray) -> np.ndarray:
    """Lower bounds on the distances from ``points`` (..., 3) to ``obstacle`` [m] (0 inside;
    a plane's signed height): the distance to its bounding box, vectorised."""
    y = (np.asarray(points) - obstacle.position) @ obstacle.rotation
    if obstacle.kind == "plane":
        return y[..., 2]
    return np.linalg.norm(np.maximum(np.abs(y) - obstacle.half_sizes, 0.0), axis=-1)


def softmin(values: Any, sharpness: float) -> Any:
    """Smooth lower bound of ``min(values)``: ``m - log(sum exp(-k (v - m))) / k``.

    It never exceeds the true minimum (by at most ``log(n) / k``), so ``softmin >= 0``
    implies every value is ``>= 0``: aggregating constraints this way stays conservative.
    ``sharpness <= 0`` returns the values unchanged.
    """
    if sharpness <= 0 or values.shape[0] <= 1:
        return values
    m = values[0]
    for i in range(1, values.shape[0]):
        m = ca.fmin(m, values[i])
    return m - ca.log(ca.sum1(ca.exp(-sharpness * (values - m)))) / sharpness
