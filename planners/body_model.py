"""The arm and hand as spheres for the avoidance constraints.

Spheres sit on segments between frames of the kinematic tree. With link sites
(:attr:`~planners.description.ArmDescription.link_sites`): along each link between
consecutive link sites (shoulder -> elbow -> wrist -> palm), and along each finger
(proximal joint -> distal joint -> fingertip), radii and counts from
:class:`~planners.settings.BodyModelSettings`. Without: fitted to the collision geoms of
every body the driven joints move (:func:`fit_spheres`). Units: metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import mujoco
import numpy as np

from planners.description import ArmDescription
from planners.errors import InvalidInputError
from planners.kinematics import Frame, TreeKinematics, quat_to_mat
from planners.obstacles import geoms_of, subtree_bodies
from planners.settings import BodyModelSettings


@dataclass(frozen=True)
class BodySphere:
    """A sphere at ``(1 - s) * a + s * b`` of radius ``radius`` [m]; ``part`` is
    ``"arm"``, ``"palm"`` or ``"finger"``."""

    a: Frame
    b: Frame
    s: float
    radius: float
    part: str
    label: str


def build_spheres(kin: TreeKinematics, arm: ArmDescription,
                  body: BodyModelSettings) -> tuple[BodySphere, ...]:
    """The sphere set of ``arm`` (see the module docstring)."""
    if not arm.link_sites:
        return fit_spheres(kin, arm, body)
    sites = [kin.site_frame(s) for s in arm.link_sites]
    nlinks = len(sites) - 1
    if len(body.link_points) != nlinks or len(body.link_radii) != nlinks:
        raise InvalidInputError(
            f"body model has {len(body.link_points)} link counts and {len(body.link_radii)} "
            f"radii; arm {arm.name!r} has {nlinks} links ({', '.join(arm.link_sites)})")
    fk = kin.function(sites)
    pos = np.array(fk(np.zeros(kin.n))[0])
    out = []
    for i in range(nlinks):
        n = body.link_points[i]
        last = i == nlinks - 1
        length = float(np.linalg.norm(pos[:, i + 1] - pos[:, i]))
        s_end = 1 - body.palm_inset / length if last and length > 0 else 1.0
        for j in range(1, n + 1):
            part = "palm" if last and j == n else "arm"
            out.append(BodySphere(sites[i], sites[i + 1], s_end * j / n, body.link_radii[i],
                                  part, f"{arm.link_sites[i]}+{j}/{n}"))
    rf = body.finger_radii
    for f in arm.fingers:
        prox, dist = kin.joint_anchor(f.proximal_joint), kin.joint_anchor(f.distal_joint)
        tip = kin.site_frame(f.tip_site)
        for a, b, s, r, lab in ((prox, dist, 0.5, rf[0], "proximal"),
                                (dist, tip, 0.0, rf[1], "distal joint"),
                                (dist, tip, 0.5, rf[2], "distal"), (dist, tip, 1.0, rf[3], "tip")):
            out.append(BodySphere(a, b, s, r, "finger", f"{f.tip_site} {lab}"))
    return tuple(out)


def fit_spheres(kin: TreeKinematics, arm: ArmDescription,
                body: BodyModelSettings) -> tuple[BodySphere, ...]:
    """Spheres that cover the collision geoms of the bodies of ``kin``'s tree: per geom, a
    row along its longest axis (capsules and cylinders: their axis; boxes, ellipsoids and
    meshes: their bounding box's), at most ``fit_spacing`` cross-section radii apart and
    at most ``fit_max_per_geom`` of them, each with the radius that covers the geom's
    cross-section and the gap to its neighbours. Spheres of bodies moved by hand joints
    are ``"finger"`` spheres, the others ``"arm"`` ones (parents before children, so the
    hand's come last)."""
    model = kin.model
    hand_bodies: set[int] = set()
    for j in arm.hand_joints:
        hand_bodies |= subtree_bodies(model, int(model.joint(j).bodyid[0]))
    out = []
    for b in kin.bodies:
        part = "finger" if b in hand_bodies else "arm"
        for g in geoms_of(model, {b}):
            row = _geom_row(model, g)
            if row is None:
                continue
            p0, p1, radius = row
            length = float(np.linalg.norm(p1 - p0))
            n = min(body.fit_max_per_geom,
                    1 + int(np.ceil(length / (body.fit_spacing * radius))) if length else 1)
            gap = length / max(n - 1, 1)
            r = float(np.sqrt(radius**2 + (gap / 2) ** 2)) if n > 1 else \
                float(np.sqrt(radius**2 + (length / 2) ** 2))
            a, c = Frame(b, p0, np.eye(3)), Frame(b, p1, np.eye(3))
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
            for k in range(n):
                s = k / (n - 1) if n > 1 else 0.5
                out.append(BodySphere(a, c, s, r, part, f"{name} {k + 1}/{n}"))
    if not out:
        raise InvalidInputError(f"arm {arm.name!r}: its bodies have no collision geoms to "
                                "fit the body spheres to; give link_sites instead")
    return tuple(out)


def _geom_row(model: mujoco.MjModel, g: int) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The segment (ends in the body frame) and cross-section radius that stand for geom
    ``g`` [m]; None for planes, height fields and other unbounded geoms."""
    G = mujoco.mjtGeom
    kind, size = int(model.geom_type[g]), model.geom_size[g]
    pos, rot = model.geom_pos[g], quat_to_mat(model.geom_quat[g])
    if kind == int(G.mjGEOM_SPHERE):
        return pos.copy(), pos.copy(), float(size[0])
    if kind in (int(G.mjGEOM_CAPSULE), int(G.mjGEOM_CYLINDER)):
        half = rot[:, 2] * size[1]
        return pos - half, pos + half, float(size[0])
    if kind in (int(G.mjGEOM_BOX), int(G.mjGEOM_ELLIPSOID)):
        centre, half = np.zeros(3), np.asarray(size, dtype=float)
    elif kind == int(G.mjGEOM_MESH):
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
    else:
        return None
    axis = int(np.argmax(half))
    rest = np.delete(half, axis)
    # The row ends on the end faces' centres: a sphere there of the cross-section's
    # radius covers the face's corners.
    radius = float(np.linalg.norm(rest))
    ends = [centre.copy(), centre.copy()]
    ends[0][axis] -= half[axis]
    ends[1][axis] += half[axis]
    return pos + rot @ ends[0], pos + rot @ ends[1], radius


def sphere_centres(kin: TreeKinematics, poses: dict[int, tuple[Any, Any]],
                   spheres: tuple[BodySphere, ...]) -> Any:
    """Sphere centres (3 x k) given :meth:`TreeKinematics.body_poses`."""
    cache: dict[int, Any] = {}

    def pos(f: Frame) -> Any:
        key = id(f)
        if key not in cache:
            cache[key] = kin.frame_pose(poses, f)[0]
        return cache[key]

    cols = []
    for sp in spheres:
        pa = pos(sp.a)
        cols.append(pa if sp.s == 0 else (1 - sp.s) * pa + sp.s * pos(sp.b))
    return ca.horzcat(*cols)
