"""The arm and hand as spheres for the avoidance constraints.

Spheres sit on segments between frames of the kinematic tree: along each link between
consecutive link sites (shoulder -> elbow -> wrist -> palm), and along each finger
(proximal joint -> distal joint -> fingertip). Radii and counts come from
:class:`~planners.settings.BodyModelSettings`. Units: metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from planners.description import ArmDescription
from planners.errors import InvalidInputError
from planners.kinematics import Frame, TreeKinematics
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
