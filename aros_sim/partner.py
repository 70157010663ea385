"""The human partner: a hand (a mocap body) that fetches a piece from the table and brings it
to the robot's open hand, holding it by a weld while it does.

The partner presents a piece the way it will go in: oriented as the slot of the transport
that follows (a wheel's axis along its axle, a column upright), in front of itself at
:data:`READY` height, and from there brings it to the hand-over pose during the robot's
request gesture (:func:`aros_sim.planning.handover_path`). Its paths are checked against the
scene (the piece must not sweep through anything standing on the table or the base) before
anything moves; the robot waits meanwhile.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import mujoco
import numpy as np

from aros_sim.planning import handover_path
from aros_sim.verdicts import geom_gap
from planners.trajectory import minjerk

LOG = logging.getLogger(__name__)

READY_X, READY_Z = -0.95, 1.25  # where the partner holds a fetched piece, its centre [m]
REACH_S = 1.2  # the partner's hand to the piece [s]
SPEED, TURN_RATE, LEG_S = 0.4, 2.0, 0.4  # a carried piece: [m/s], [rad/s], shortest leg [s]
ARC_M = 0.12  # the partner's empty hand rises this much above its straight path [m]
HOLD_OFFSET = np.array([-0.09, 0.0, 0.0])  # the partner's hand from the piece's centre [m]
CLEARANCE_M = 0.005  # a piece the partner carries keeps this far from the scene [m]
SAMPLES = 60  # path samples checked against the scene
SLIDE_RISES_M = (0.05, 0.10, 0.15)  # heights a piece is slid out toward the partner at [m]


@dataclass(frozen=True)
class Fetch:
    """The partner's fetch of a piece: its hand's poses, one per physics step, to the piece
    (``reach``) and with it up to the ready pose (``carry``), and that pose."""

    reach: tuple[np.ndarray, np.ndarray]  # (n, 3) positions [m], (n, 4) quaternions
    carry: tuple[np.ndarray, np.ndarray]
    ready: tuple[np.ndarray, np.ndarray]  # the piece's position [m] and rotation at the end


def weld_lag_steps(model: mujoco.MjModel, weld: int) -> int:
    """Physics steps by which a piece the partner's hand carries by the weld ``weld`` trails
    the hand.

    The hand is a mocap body: MuJoCo gives it no velocity, so the weld's damping acts on the
    piece's whole velocity and, at a steady speed v, holds it back by ``b v / k`` from the
    hand. With the constraint's reference ``a = -b v - k r``, ``b = 2 / (dmax tc)`` and
    ``k = d / (dmax^2 tc^2 zeta^2)`` (``solref = (tc, zeta)``, ``d`` = ``dmax`` once the
    violation exceeds the impedance's width), that is ``2 tc zeta^2`` seconds of the path:
    0.02 s (8 mm at 0.4 m/s) for ``solref = (0.01, 1)``. A stiffness-damping ``solref``
    (both negative) gives ``b / k`` directly.
    """
    tc, zeta = (float(x) for x in model.eq_solref[weld])
    if tc > 0:
        tc = max(tc, 2.0 * model.opt.timestep)  # MuJoCo's own floor on the time constant
        lag = 2.0 * tc * zeta**2
    else:
        lag = zeta / tc if tc < 0 else 0.0  # solref = (-k, -b): b / k
    return max(0, int(round(lag / model.opt.timestep)))


def lead(path: tuple[np.ndarray, np.ndarray], steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The hand's poses (positions, quaternions, one per physics step) ``steps`` ahead along
    ``path``, holding the last pose: commanded so, the hand makes the piece it carries by a
    weld follow ``path`` itself (:func:`weld_lag_steps`)."""
    if steps <= 0:
        return path
    rows = np.minimum(np.arange(len(path[0])) + steps, len(path[0]) - 1)
    return path[0][rows], path[1][rows]


def weld_relpose(data: mujoco.MjData, hand: int, obj: int) -> np.ndarray:
    """A weld's ``eq_data`` (anchor, relative position, relative quaternion, torque scale)
    that holds ``obj`` where it is now relative to the ``hand`` body."""
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, data.xquat[hand])
    rel = np.zeros(3)
    mujoco.mju_rotVecQuat(rel, data.xpos[obj] - data.xpos[hand], inv)
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, inv, data.xquat[obj])
    return np.concatenate([np.zeros(3), rel, quat, [1.0]])


def ready_pose(place_y: float, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the partner holds a piece before handing it over: in front of itself, level with
    the hand-over place ``place_y``, turned to ``rot`` [m]."""
    return np.array([READY_X, place_y, READY_Z]), np.asarray(rot, float)


def plan_fetch(model: mujoco.MjModel, data: mujoco.MjData, hand: int, obj: int,
               ready: tuple[np.ndarray, np.ndarray], skip: set[int]) -> Fetch | str:
    """The partner's fetch of ``obj`` from where it lies to ``ready``, or why it cannot. The
    piece goes by one of :func:`_routes` (the first whose way is clear): it must keep
    :data:`CLEARANCE_M` from everything but what it leaves (its support) and the bodies in
    ``skip`` (the robot, the partner)."""
    dt = model.opt.timestep
    mocap = model.body_mocapid[hand]
    hand_quat = data.mocap_quat[mocap].copy()
    p_obj, r_obj = data.xpos[obj].copy(), data.xmat[obj].reshape(3, 3).copy()
    grab = p_obj + HOLD_OFFSET
    n_reach = max(1, int(round(REACH_S / dt)))
    s = (np.arange(n_reach) + 1) / n_reach
    a = minjerk(s)[:, None]
    reach_pos = data.mocap_pos[mocap] + a * (grab - data.mocap_pos[mocap])
    reach_pos[:, 2] += ARC_M * np.sin(np.pi * a[:, 0])
    reach = (reach_pos, np.tile(hand_quat, (n_reach, 1)))
    best = -np.inf
    for route in _routes(p_obj, r_obj, ready):
        obj_pos, obj_quat = _along(route, dt)
        gap = path_clearance(model, data, obj, obj_pos, obj_quat, skip,
                             support=(p_obj, data.xquat[obj].copy()))
        if gap >= CLEARANCE_M:
            # the hand holds the piece rigidly (the weld): it turns with it
            carry = hand_along(obj_pos, obj_quat, p_obj, r_obj, grab, hand_quat)
            return Fetch(reach, carry, (np.asarray(ready[0], float),
                                        np.asarray(ready[1], float)))
        best = max(best, gap)
    return (f"the partner cannot bring '{model.body(obj).name}' up: on every route it would "
            f"come {best * 1000:.1f} mm from the scene")


def hand_along(obj_pos: np.ndarray, obj_quat: np.ndarray, p0: np.ndarray, r0: np.ndarray,
               hand_pos: np.ndarray, hand_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The poses of a hand that holds a piece rigidly (a weld) while the piece moves along
    (``obj_pos``, ``obj_quat``), one per row: the hand at (``hand_pos``, ``hand_quat``) when
    the piece is at (``p0``, rotation ``r0``)."""
    r_hand = np.zeros(9)
    mujoco.mju_quat2Mat(r_hand, np.asarray(hand_quat, float))
    rel_pos = r0.T @ (np.asarray(hand_pos, float) - p0)
    rel_rot = r0.T @ r_hand.reshape(3, 3)
    positions, quats = np.zeros((len(obj_pos), 3)), np.zeros((len(obj_pos), 4))
    rot = np.zeros(9)
    for k in range(len(obj_pos)):
        mujoco.mju_quat2Mat(rot, obj_quat[k])
        r = rot.reshape(3, 3)
        positions[k] = obj_pos[k] + r @ rel_pos
        mujoco.mju_mat2Quat(quats[k], (r @ rel_rot).ravel())
    return positions, quats


def _routes(p: np.ndarray, rot: np.ndarray, ready: tuple[np.ndarray, np.ndarray]
            ) -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """Ways (waypoints: position [m], rotation) for a piece from the table to ``ready``. The
    piece turns only on the partner's side of the table (x = READY_X), clear of the base:
    slid out low toward the partner first (from under the base plate's edge), or lifted to
    the ready height first, or slid out higher (over what lies between); as a last resort,
    straight across, turning on the way."""
    (goal, turn) = ready
    z = float(goal[2])
    out_high = np.array([READY_X, p[1], z])
    slid = [  # raised a little, slid out toward the partner at that height, then up
        [(p, rot), (p + [0.0, 0.0, rise], rot), (np.array([READY_X, p[1], p[2] + rise]), rot),
         (out_high, rot), (out_high, turn), (goal, turn)]
        for rise in SLIDE_RISES_M if p[2] + rise < z]
    return [
        *slid[:1],
        [(p, rot), (np.array([p[0], p[1], z]), rot), (out_high, rot), (out_high, turn),
         (goal, turn)],
        *slid[1:],
        [(p, rot), (np.array([p[0], p[1], z]), rot), (goal, turn)],
    ]


def _along(route: list[tuple[np.ndarray, np.ndarray]], dt: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Poses one physics step apart along ``route``: each leg a minimum-jerk movement taking
    its length over :data:`SPEED` (a turn: its angle over :data:`TURN_RATE`), at least
    :data:`LEG_S`."""
    positions, quats = [], []
    for (p0, r0), (p1, r1) in zip(route[:-1], route[1:], strict=True):
        angle = np.arccos(np.clip((np.trace(r0.T @ r1) - 1.0) / 2.0, -1.0, 1.0))
        seconds = max(LEG_S, float(np.linalg.norm(p1 - p0)) / SPEED, angle / TURN_RATE)
        n = max(1, int(round(seconds / dt)))
        pos, quat = handover_path(p0, r0, p1, r1, (np.arange(n) + 1) / n)
        positions.append(pos)
        quats.append(quat)
    return np.concatenate(positions), np.concatenate(quats)


def path_clearance(model: mujoco.MjModel, data: mujoco.MjData, obj: int, positions: np.ndarray,
                   quats: np.ndarray, skip: set[int],
                   support: tuple[np.ndarray, np.ndarray] | None = None,
                   enough: float = CLEARANCE_M) -> float:
    """Smallest distance [m] between ``obj`` moved along (``positions``, ``quats``) and the
    rest of the scene (without the bodies in ``skip``), over :data:`SAMPLES` samples;
    ``support``: a pose (position, quaternion) of the piece whose resting contacts are left
    out (where it is lifted off, or put down). The check stops at the first sample nearer
    than ``enough`` [m] (its distance is returned then)."""
    scratch = mujoco.MjData(model)
    scratch.qpos[:] = data.qpos
    scratch.mocap_pos[:] = data.mocap_pos
    scratch.mocap_quat[:] = data.mocap_quat
    adr = model.jnt_qposadr[model.body_jntadr[obj]]
    own = [g for g in range(model.ngeom) if model.geom_bodyid[g] == obj]
    scene = [g for g in range(model.ngeom) if model.geom_bodyid[g] != obj
             and model.geom_bodyid[g] not in skip
             and (model.geom_contype[g] or model.geom_conaffinity[g])]
    if support is not None:
        scratch.qpos[adr:adr + 3], scratch.qpos[adr + 3:adr + 7] = support
        mujoco.mj_kinematics(model, scratch)
        scene = [g for g in scene if geom_gap(model, scratch, own, [g], 0.01) > 0.005]
    best = np.inf
    for k in np.linspace(0, len(positions) - 1, SAMPLES).astype(int):
        scratch.qpos[adr:adr + 3], scratch.qpos[adr + 3:adr + 7] = positions[k], quats[k]
        mujoco.mj_kinematics(model, scratch)
        best = min(best, geom_gap(model, scratch, own, scene))
        if best < enough:  # name what it comes near (the caller says how near)
            near = min(scene, key=lambda g: geom_gap(model, scratch, own, [g]))
            LOG.info("%s comes %.4f m from %s", model.body(obj).name, best,
                     model.geom(near).name)
            break
    return float(best)


def plan_put_back(model: mujoco.MjModel, data: mujoco.MjData, hand: int, obj: int,
                  origin: tuple[np.ndarray, np.ndarray], ready: np.ndarray, skip: set[int]
                  ) -> tuple[np.ndarray, np.ndarray] | str:
    """The partner's hand poses (one per physics step) that put the piece it holds back where
    it fetched it from (``origin``: position [m], rotation): back to the ``ready`` position
    first, then the fetch's routes the other way; or why it cannot."""
    dt = model.opt.timestep
    mocap = model.body_mocapid[hand]
    p_now, r_now = data.xpos[obj].copy(), data.xmat[obj].reshape(3, 3).copy()
    quat0 = np.zeros(4)
    mujoco.mju_mat2Quat(quat0, np.asarray(origin[1], float).ravel())
    best = -np.inf
    for route in _routes(*origin, (np.asarray(ready, float), r_now)):
        positions, quats = _along([(p_now, r_now), *route[::-1]], dt)
        gap = path_clearance(model, data, obj, positions, quats, skip,
                             support=(np.asarray(origin[0], float), quat0))
        if gap >= CLEARANCE_M:
            return hand_along(positions, quats, p_now, r_now, data.mocap_pos[mocap],
                              data.mocap_quat[mocap])
        best = max(best, gap)
    return (f"the partner cannot put '{model.body(obj).name}' back: on every route it would "
            f"come {best * 1000:.1f} mm from the scene")
