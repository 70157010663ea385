"""Finger closure: the finger angle at which the hand closes on an object.

The hand geometry is read from the model through the planner's kinematics: each finger's
joint anchors and fingertip site, expressed in the palm frame (z = approach axis), projected
on the finger's flexion plane (spanned by the approach axis and the finger's closing
direction ``c = axis_proximal x z``). The object is centred on the approach axis and
``radius`` is its half width along the closing direction. The contact equation is
transcendental in the finger angle and solved by Newton-Raphson (derivative by automatic
differentiation),
safeguarded by a bracket found on a grid over the proximal joint's range:

- ``precision`` (fingertip grip): the fingertip site lies at the object's half width from
  the approach axis along the closing direction, ``|c . p_tip(theta)| = r``. The palm
  stands off so that the object's centre is level with the fingertips.
- ``full`` (wrap): the object touches the palm (centre at ``r + palm_clearance`` along the
  approach axis, plus however far the finger bases protrude past the palm site) and the
  finger closes until its links (segments proximal anchor -> distal anchor -> fingertip) are
  at ``r + pad`` from the centre; ``pad`` is the fingertip site's offset from its link's
  axis (its distance from the distal body's x axis).

Units: metres and radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import casadi as ca
import mujoco
import numpy as np

from planners.errors import InvalidInputError
from planners.kinematics import TreeKinematics

if TYPE_CHECKING:
    from planners.description import ArmDescription

Grip = Literal["precision", "full"]
GRIPS = ("precision", "full")


@dataclass(frozen=True)
class GraspClosure:
    """Result of :func:`finger_closure`.

    Attributes:
        angles: Finger variable [rad] closing each finger on the object, per finger.
        standoff: Palm-to-object-centre distance along the approach axis [m].
        converged: Whether every finger found a contact in its joint range.
        residuals: Contact-equation residual per finger [m].
        opening: Sign of the change of the hand variables that opens the hand (-1: the
            fingers close as their angles grow; +1: a jaw closes as its value falls).
    """

    angles: tuple[float, ...]
    standoff: float
    converged: bool
    residuals: tuple[float, ...]
    opening: float = -1.0


def _palm_protrusion(model: mujoco.MjModel, arm: ArmDescription) -> float:
    """How far the palm's rigid parts (the palm and the finger bases up to the proximal
    joints) reach past the palm site along the approach axis [m], at the model's reference
    pose: a wrapped object must stand off that much more (0 when nothing protrudes)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    sid = model.site(arm.palm_site).id
    palm_body = int(model.site_bodyid[sid])
    prox_bodies = {int(model.jnt_bodyid[model.joint(f.proximal_joint).id]) for f in arm.fingers}
    rigid = {palm_body}
    for b in prox_bodies:  # bodies between the palm and each proximal link
        b = int(model.body_parentid[b])
        while b not in rigid and b > 0:
            rigid.add(b)
            b = int(model.body_parentid[b])
    rot = data.site_xmat[sid].reshape(3, 3)
    out = 0.0
    for g in range(model.ngeom):
        if int(model.geom_bodyid[g]) not in rigid or not (model.geom_contype[g]
                                                          or model.geom_conaffinity[g]):
            continue
        centre = rot.T @ (data.geom_xpos[g] - data.site_xpos[sid])
        axes = rot.T @ data.geom_xmat[g].reshape(3, 3)
        out = max(out, float(centre[2]) + geom_extent(model, g, axes[2]))
    return out


def geom_extent(model: mujoco.MjModel, g: int, u: np.ndarray) -> float:
    """Half extent of geom ``g`` along direction ``u`` given in the geom's frame [m]."""
    size, kind = model.geom_size[g], int(model.geom_type[g])
    G = mujoco.mjtGeom  # compared as ints: an enum on the left of == never equals a number
    if kind == int(G.mjGEOM_BOX):
        return float(np.abs(u) @ size)
    if kind == int(G.mjGEOM_SPHERE):
        return float(size[0])
    if kind in (int(G.mjGEOM_CYLINDER), int(G.mjGEOM_CAPSULE)):
        along = abs(float(u[2])) * size[1]
        if kind == int(G.mjGEOM_CAPSULE):
            return float(along + size[0])
        return float(along + size[0] * math.sqrt(max(0.0, 1.0 - float(u[2]) ** 2)))
    if kind == int(G.mjGEOM_ELLIPSOID):
        return float(np.linalg.norm(size * u))
    return float(model.geom_rbound[g])  # meshes and others: the bounding sphere


def _segment_distance(c: ca.SX, a: ca.SX, b: ca.SX) -> ca.SX:
    ab = b - a
    s = ca.fmin(ca.fmax(ca.dot(c - a, ab) / ca.dot(ab, ab), 0), 1)
    return ca.norm_2(c - (a + s * ab))


class FingerClosure:
    """Contact equations of one hand, built once; :meth:`solve` per object.

    Args:
        model: The MuJoCo model.
        arm: The arm and hand description (must have fingers).
        spread: Spread variable during the grasp [rad] (the paper: 0).
    """

    def __init__(self, model: mujoco.MjModel, arm: ArmDescription, spread: float = 0.0) -> None:
        if not arm.fingers:
            raise InvalidInputError(f"arm {arm.name!r} has no fingers to close")
        kin = TreeKinematics(model, arm.driven_joints)
        a, b = arm.hand_map()
        theta = ca.SX.sym("theta")
        q = ca.vertcat(ca.DM.zeros(len(arm.arm_joints)), ca.DM(a) @ ca.vertcat(spread, theta)
                       + ca.DM(b))
        poses = kin.body_poses(q)
        p_palm, r_palm = kin.frame_pose(poses, kin.site_frame(arm.palm_site))

        def local(frame):  # noqa: ANN001, ANN202
            return r_palm.T @ (kin.frame_pose(poses, frame)[0] - p_palm)

        def plane(p, c):  # noqa: ANN001, ANN202
            return ca.vertcat(ca.dot(p, c), p[2])

        radius = ca.SX.sym("r")
        centre_h = ca.SX.sym("h")
        self._precision, self._full, self._tip_height = [], [], []
        self.pads = []
        for f in arm.fingers:
            jid = model.joint(f.proximal_joint).id
            axis = r_palm.T @ poses[int(model.jnt_bodyid[jid])][1] @ ca.DM(model.jnt_axis[jid])
            c = ca.cross(axis, ca.DM([0, 0, 1]))
            c = c / ca.norm_2(c)
            prox = plane(local(kin.joint_anchor(f.proximal_joint)), c)
            dist = plane(local(kin.joint_anchor(f.distal_joint)), c)
            tip3 = local(kin.site_frame(f.tip_site))
            tip = plane(tip3, c)
            sid = model.site(f.tip_site).id
            pad = float(np.linalg.norm(model.site_pos[sid][1:]))
            self.pads.append(pad)
            rho = ca.fabs(tip[0])
            centre2 = ca.vertcat(0, centre_h)
            d = ca.fmin(_segment_distance(centre2, prox, dist),
                        _segment_distance(centre2, dist, tip))
            for store, expr, args in ((self._precision, rho - radius, [theta, radius]),
                                      (self._full, d - radius - pad,
                                       [theta, radius, centre_h])):
                store.append(ca.Function("f", args, [expr, ca.jacobian(expr, theta)]))
            self._tip_height.append(ca.Function("h", [theta], [tip3[2]]))
        jid = model.joint(arm.fingers[0].proximal_joint).id
        self.range = (float(model.jnt_range[jid, 0]), float(model.jnt_range[jid, 1]))
        self.palm_protrusion = _palm_protrusion(model, arm)

    def solve(self, radius: float, grip: Grip = "precision", palm_clearance: float = 0.001,
              tol: float = 1e-10, grid: int = 60) -> GraspClosure:
        """Finger angles that close the hand on an object of ``radius`` [m].

        Args:
            radius: Object radius in the closing plane [m] (> 0).
            grip: ``"precision"`` or ``"full"``.
            palm_clearance: For ``full``: gap between palm and object [m].
            tol: Newton tolerance on the residual [m].
            grid: Grid points used to bracket the first contact.
        """
        if not (radius > 0 and math.isfinite(radius)):
            raise InvalidInputError(f"object radius {radius!r} m must be positive and finite")
        if grip not in GRIPS:
            raise InvalidInputError(f"grip {grip!r} is unknown. Available: {', '.join(GRIPS)}")
        standoff = radius + palm_clearance + self.palm_protrusion
        funcs = self._precision if grip == "precision" else self._full
        extra = [radius] if grip == "precision" else [radius, standoff]
        angles, residuals, ok = [], [], True
        for f in funcs:
            th, res, conv = _newton(lambda t, f=f: f(t, *extra), self.range, tol, grid)
            angles.append(float(th))
            residuals.append(float(res))
            ok = ok and conv
        if grip == "precision":
            standoff = float(np.mean([float(h(a)) for h, a in
                                      zip(self._tip_height, angles, strict=True)]))
        return GraspClosure(tuple(angles), standoff, ok, tuple(residuals))


def _newton(f, rng: tuple[float, float], tol: float, grid: int) -> tuple[float, float, bool]:  # noqa: ANN001
    """First root of ``f`` (closing from ``rng[0]``): bracket on a grid, then safeguarded NR."""
    ts = np.linspace(rng[0], rng[1], grid)
    vals = [float(f(t)[0]) for t in ts]
    k = next((i for i in range(grid - 1) if vals[i] > 0 >= vals[i + 1]), None)
    if k is None:  # no contact in range: report the closest approach
        i = int(np.argmin(np.abs(vals)))
        return float(ts[i]), vals[i], False
    lo, hi = ts[k], ts[k + 1]
    t = 0.5 * (lo + hi)
    for _ in range(50):
        val, der = (float(v) for v in f(t))
        if abs(val) < tol:
            return t, val, True
        if val > 0:
            lo = t
        else:
            hi = t
        step = t - val / der if der != 0 else 0.5 * (lo + hi)
        t = step if lo < step < hi else 0.5 * (lo + hi)
    val = float(f(t)[0])
    return t, val, abs(val) < 1e3 * tol
