"""Where to stand a piece up for a regrasp: spots at the edges of the scene's level surfaces.

A wheel or nut lying flat can only be picked up from above, the palm on its axis, and an
axle's end sticks out through it once it is seated: no grasp of a lying piece can slide it
onto an axle. A person stands such a piece up on its rim first and takes it again from above
(the rim pinch). Standing it up, the hand holds it by its faces with the palm beside it and
the forearm level with it: on the open table the wrist would then be in the table. So the
piece is stood up just inside an edge of a level surface (the table, the base plate), its
axis pointing out over the edge, where the wrist has room below the surface's level.
"""

from __future__ import annotations

from collections.abc import Iterator

import mujoco
import numpy as np

from aros_sim.planning import UP, _tilted, body_geoms
from aros_sim.verdicts import geom_gap

MIN_SURFACE = 0.10  # a level box face at least this long each way can take a piece [m]
EDGE_INSET = 0.012  # the piece's face this far inside the edge [m]
CLEAR = 0.015  # the standing piece this far from everything but its support [m]
STEP = 0.10  # spots along each edge, this far apart [m]
# A spot the hand can work at: this far from the shoulder (ARoS's palm reaches ~1.04 m, and
# it stands beside the piece, not over it; nearer than the lower bound the elbow has no
# room) [m].
REACH = (0.45, 0.85)
MAX_SPOTS = 12
SET_DOWN_GAP = 0.002  # a spot's centre puts the piece's corners this far over the surface [m]
# Set down this close to balancing on a corner, a piece may tip onto either flat beside it:
# a wheel set down 1 deg off its corner rolled the other way, 38 mm from the rest predicted
# (aros sweep --n 20 --seed 4, scene 6) [rad].
TIE = np.radians(5.0)


def level_surfaces(model: mujoco.MjModel, data: mujoco.MjData,
                   skip: set[int]) -> list[int]:
    """Static box geoms whose top face is level and large enough to stand a piece on."""
    out = []
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        if (b in skip or model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX
                or not (model.geom_contype[g] or model.geom_conaffinity[g])
                or model.body_jntnum[b] > 0 or model.body_mocapid[b] >= 0):
            continue
        rot = data.geom_xmat[g].reshape(3, 3)
        if rot[:, 2] @ UP > 0.999 and min(model.geom_size[g][:2]) >= 0.5 * MIN_SURFACE:
            out.append(g)
    return out


def stand_spots(model: mujoco.MjModel, data: mujoco.MjData, obj: int, radius: float,
                half_thickness: float, skip: set[int], shoulder: np.ndarray
                ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Poses (centre [m], rotation with z the piece's axis and x down) for standing ``obj``
    (a disc of ``radius`` [m] to its corners and ``half_thickness`` [m]) on its rim, its
    corners ``SET_DOWN_GAP`` over the surface, just
    inside an edge of a level surface, its axis pointing out over the edge; within
    ``REACH`` of the arm's ``shoulder`` [m], the nearest to where the piece is first, only
    those clear of everything else. ``skip``: bodies that are no surfaces (the robot, the
    partner)."""
    scratch = mujoco.MjData(model)
    scratch.qpos[:] = data.qpos
    adr = model.jnt_qposadr[model.body_jntadr[obj]]
    own = body_geoms(model, obj)
    here = data.xpos[obj].copy()
    spots = []
    for g in level_surfaces(model, data, skip | {obj}):
        rot, size = data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        top = data.geom_xpos[g] + size[2] * rot[:, 2]
        for k in (0, 1):
            for sign in (1.0, -1.0):
                out = sign * rot[:, k]
                along = rot[:, 1 - k]
                edge = top + (size[k] - half_thickness - EDGE_INSET) * out
                half = size[1 - k] - radius
                for s in np.arange(-half, half + 1e-9, STEP):
                    centre = edge + s * along + (radius + SET_DOWN_GAP) * UP
                    if REACH[0] <= np.linalg.norm(centre - shoulder) <= REACH[1]:
                        spots.append((float(np.linalg.norm(centre - here)), g, centre, out))
    spots.sort(key=lambda row: row[0])
    scene = [g for g in range(model.ngeom)
             if int(model.geom_bodyid[g]) not in skip | {obj}
             and (model.geom_contype[g] or model.geom_conaffinity[g])]
    found = 0
    for _, support, centre, axis in spots:
        frame = np.column_stack([-UP, np.cross(axis, -UP), axis])
        scratch.qpos[adr:adr + 3] = centre
        mujoco.mju_mat2Quat(scratch.qpos[adr + 3:adr + 7], frame.ravel())
        mujoco.mj_kinematics(model, scratch)
        others = [g for g in scene if g != support]
        if geom_gap(model, scratch, own, others, CLEAR) < CLEAR:
            continue
        if geom_gap(model, scratch, own, [support], CLEAR) < 0.0:
            continue
        yield centre, frame
        found += 1
        if found == MAX_SPOTS:
            return


def rest_on_rim(centre: np.ndarray, rot: np.ndarray, corner_radius: float, sides: int,
                surface: float, other: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Where a piece let go above a level surface comes to rest: a regular ``sides``-gon
    ring (corners ``corner_radius`` [m] from its axis, its flats' normals at the frame's
    x axis and every ``1 / sides`` turn after it), its axis level, its centre at
    ``centre`` [m] and frame ``rot`` over the surface at height ``surface`` [m]. It drops
    onto its lowest corner and tips about it onto the flat nearest down (where the hand's
    free turn left it between two flats, a person's fingers let it roll the same way);
    ``other``: onto the flat on the lowest corner's other side (set down all but on that
    corner, it may go either way: :func:`tips_either_way`). Returns (centre [m],
    rotation)."""
    axis = rot[:, 2]
    step = 2.0 * np.pi / sides
    corners = [corner_radius * (rot @ np.array([np.cos(a), np.sin(a), 0.0]))
               for a in step * (np.arange(sides) + 0.5)]
    low = min(corners, key=lambda c: float(c @ UP))
    centre = centre - (float((centre + low) @ UP) - surface) * UP
    normals = [rot @ np.array([np.cos(a), np.sin(a), 0.0]) for a in step * np.arange(sides)]
    flat = sorted(normals, key=lambda n: float(n @ UP))[1 if other else 0]
    angle = float(np.arctan2(np.cross(flat, -UP) @ axis, flat @ -UP))
    turn = _tilted(axis, angle)
    pivot = centre + low
    return pivot + turn @ (centre - pivot), turn @ rot


def tips_either_way(rot: np.ndarray, sides: int) -> bool:
    """Whether a ring (as :func:`rest_on_rim`'s) turned ``rot`` stands within ``TIE`` of
    balancing on a corner: which flat it tips onto is then down to the last nudge."""
    step = 2.0 * np.pi / sides
    corners = [rot @ np.array([np.cos(a), np.sin(a), 0.0]) for a in step * (np.arange(sides) + 0.5)]
    return max(float(-c @ UP) for c in corners) > np.cos(TIE)
