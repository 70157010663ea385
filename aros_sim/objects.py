"""Task objects of the toy-vehicle scene as primitive geometry, emitted as MJCF or into an MjSpec.

One description per object kind (a list of primitive geoms in the object's own frame) serves
both `assets/scene.xml` (written by ``scripts/build_assets.py``) and scenarios that place their
own objects and obstacles through :func:`add_object` / :func:`add_obstacle`. Every object's
local z axis is its symmetry axis: a wheel or nut lying flat on the table has z up, a column
lying on the table has z along the world y axis.

Wheels and nuts are rings of boxes around a central hole so that they slide over the axles of
the base; columns are solid cylinders that stand in sockets. Units: metres, kilograms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from aros_sim.errors import ScenarioError

# Object dimensions (from the reference scene, ../shared/aros_reference.md).
WHEEL_RADIUS = 0.07
WHEEL_THICKNESS = 0.04
WHEEL_HOLE_RADIUS = 0.017
WHEEL_MASS = 0.20
NUT_CIRCUMRADIUS = 0.05
NUT_THICKNESS = 0.04
NUT_HOLE_RADIUS = 0.015
NUT_MASS = 0.10
COLUMN_RADIUS = 0.045
COLUMN_LENGTH = 0.34
COLUMN_MASS = 0.30

OBJECT_FRICTION = (1.0, 0.01, 0.001)
OBJECT_KINDS = ("wheel", "nut", "column", "box", "cylinder", "sphere")
PRIMITIVE_KINDS = ("box", "cylinder", "sphere")

_COLORS = {
    "wheel": (0.15, 0.15, 0.17, 1.0),
    "nut": (0.85, 0.65, 0.13, 1.0),
    "column": (0.2, 0.35, 0.85, 1.0),
    "box": (0.55, 0.4, 0.3, 1.0),
    "cylinder": (0.45, 0.55, 0.45, 1.0),
    "sphere": (0.7, 0.3, 0.3, 1.0),
}
COLUMN_COLORS = {
    "blue": (0.15, 0.3, 0.9, 1.0),
    "red": (0.85, 0.15, 0.15, 1.0),
    "green": (0.15, 0.7, 0.25, 1.0),
    "magenta": (0.85, 0.15, 0.75, 1.0),
}


@dataclass(frozen=True)
class Primitive:
    """One geom of an object, in the object's frame.

    Attributes:
        type: ``box``, ``cylinder`` or ``sphere``.
        size: MuJoCo size (half extents for a box; radius, half length for a cylinder) [m].
        pos: position in the object frame [m].
        yaw: rotation about the object's z axis [rad].
    """

    type: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0

    def volume(self) -> float:
        if self.type == "box":
            return 8.0 * self.size[0] * self.size[1] * self.size[2]
        if self.type == "cylinder":
            return math.pi * self.size[0] ** 2 * 2.0 * self.size[1]
        return 4.0 / 3.0 * math.pi * self.size[0] ** 3


@dataclass(frozen=True)
class ObjectShape:
    """The primitive geoms of one object and its total mass [kg]."""

    kind: str
    parts: tuple[Primitive, ...]
    mass: float
    rgba: tuple[float, float, float, float]
    extra: dict = field(default_factory=dict)

    @property
    def density(self) -> float:
        return self.mass / sum(p.volume() for p in self.parts)


def ring(
    inner: float, outer: float, half_height: float, n: int, side: float | None = None
) -> tuple[Primitive, ...]:
    """A ring of ``n`` boxes between radii ``inner`` and ``outer`` (a polygon with a hole)."""
    half_radial = 0.5 * (outer - inner)
    centre = 0.5 * (outer + inner)
    half_tangent = 0.5 * side if side is not None else outer * math.tan(math.pi / n)
    parts = []
    for k in range(n):
        yaw = 2.0 * math.pi * k / n
        pos = (centre * math.cos(yaw), centre * math.sin(yaw), 0.0)
        parts.append(Primitive("box", (half_radial, half_tangent, half_height), pos, yaw))
    return tuple(parts)


def wheel_shape() -> ObjectShape:
    parts = ring(WHEEL_HOLE_RADIUS, WHEEL_RADIUS, 0.5 * WHEEL_THICKNESS, 12)
    return ObjectShape("wheel", parts, WHEEL_MASS, _COLORS["wheel"])


def nut_shape() -> ObjectShape:
    apothem = NUT_CIRCUMRADIUS * math.cos(math.pi / 6.0)
    parts = ring(NUT_HOLE_RADIUS, apothem, 0.5 * NUT_THICKNESS, 6, side=NUT_CIRCUMRADIUS)
    return ObjectShape("nut", parts, NUT_MASS, _COLORS["nut"])


def column_shape(color: str | None = None) -> ObjectShape:
    part = Primitive("cylinder", (COLUMN_RADIUS, 0.5 * COLUMN_LENGTH))
    rgba = COLUMN_COLORS.get(color or "", _COLORS["column"])
    return ObjectShape("column", (part,), COLUMN_MASS, rgba)


def primitive_shape(kind: str, size: tuple[float, ...], mass: float) -> ObjectShape:
    """A single-geom object; ``size`` is the full extent (box: x y z; cylinder: diameter
    length; sphere: diameter) [m]."""
    expected = {"box": 3, "cylinder": 2, "sphere": 1}[kind]
    if len(size) != expected or not all(math.isfinite(s) and s > 0 for s in size):
        raise ScenarioError(
            f"size of a {kind} must be {expected} positive finite numbers (full extents in m), "
            f"got {list(size)}"
        )
    half = tuple(0.5 * s for s in size)
    return ObjectShape(kind, (Primitive(kind, half),), mass, _COLORS[kind])


def shape_for(kind: str, size: tuple[float, ...] | None = None, mass: float | None = None,
              color: str | None = None) -> ObjectShape:
    """The shape of an object kind (one of :data:`OBJECT_KINDS`)."""
    if kind == "wheel":
        return wheel_shape()
    if kind == "nut":
        return nut_shape()
    if kind == "column":
        return column_shape(color)
    if kind in PRIMITIVE_KINDS:
        if size is None:
            raise ScenarioError(f"a {kind} needs a size (full extents in m)")
        return primitive_shape(kind, tuple(float(s) for s in size), 0.2 if mass is None else mass)
    raise ScenarioError(f"unknown object kind '{kind}'; allowed: {', '.join(OBJECT_KINDS)}")


def half_height(shape: ObjectShape) -> float:
    """Half extent of the object along its own z axis [m]."""
    top = 0.0
    for p in shape.parts:
        h = p.size[2] if p.type == "box" else (p.size[1] if p.type == "cylinder" else p.size[0])
        top = max(top, abs(p.pos[2]) + h)
    return top


def _yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))


def _fmt(values) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def object_xml(shape: ObjectShape, name: str, pos, quat=(1.0, 0.0, 0.0, 0.0),
               indent: str = "    ", free: bool = True) -> str:
    """The MJCF ``<body>`` of an object named ``name`` (geoms ``<name>_g<k>``)."""
    lines = [f'{indent}<body name="{name}" pos="{_fmt(pos)}" quat="{_fmt(quat)}">']
    if free:
        lines.append(f'{indent}  <freejoint name="{name}_free"/>')
    rgba = _fmt(shape.rgba)
    for k, p in enumerate(shape.parts):
        lines.append(
            f'{indent}  <geom name="{name}_g{k}" type="{p.type}" size="{_fmt(p.size)}" '
            f'pos="{_fmt(p.pos)}" quat="{_fmt(_yaw_quat(p.yaw))}" rgba="{rgba}" '
            f'density="{shape.density:.6g}" friction="{_fmt(OBJECT_FRICTION)}" condim="4" '
            f'group="1"/>'
        )
    lines.append(f'{indent}  <site name="{name}_centre" size="0.005" group="4"/>')
    lines.append(f"{indent}</body>")
    return "\n".join(lines)


_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
}


def add_object(spec: mujoco.MjSpec, shape: ObjectShape, name: str, pos, quat=(1.0, 0, 0, 0),
               free: bool = True) -> mujoco.MjsBody:
    """Add an object (free body, or static when ``free`` is False) to ``spec``'s world."""
    if spec.body(name) is not None:
        raise ScenarioError(f"object name '{name}' is already used in the scene")
    body = spec.worldbody.add_body(name=name, pos=list(pos), quat=list(quat))
    if free:
        body.add_freejoint(name=f"{name}_free")
    for k, p in enumerate(shape.parts):
        body.add_geom(
            name=f"{name}_g{k}",
            type=_GEOM_TYPES[p.type],
            size=list(p.size) + [0.0] * (3 - len(p.size)),
            pos=list(p.pos),
            quat=list(_yaw_quat(p.yaw)),
            rgba=list(shape.rgba),
            density=shape.density,
            friction=list(OBJECT_FRICTION),
            condim=4,
            group=1,
        )
    body.add_site(name=f"{name}_centre", size=[0.005, 0, 0], group=4)
    return body


def euler_deg_to_quat(euler_deg) -> np.ndarray:
    """Euler angles [deg] about the fixed world x, then y, then z axes (extrinsic, MuJoCo's
    ``eulerseq="XYZ"``) to a quaternion (w, x, y, z)."""
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, np.radians(np.asarray(euler_deg, dtype=float)), "XYZ")
    return quat
