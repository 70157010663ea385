"""Collision verdicts from MuJoCo contacts, and grasp and placement measurements.

Rules (the execution issue):
- a contact between a robot geom and anything is a collision, except hand geoms touching the
  object being grasped or carried;
- a contact between the carried object and anything but the hand holding it, the slot's
  geoms (axle, socket, plate) or its resting surface is a collision;
- a contact between the human partner and the robot is a collision (a robot contact).
Contacts are classified with per-geom lookup tables built once, vectorised over the step's
contacts.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from aros_sim import model as aros_model
from aros_sim import names

BOTH_HANDS = 2  # ContactMonitor.allow: either hand may touch the object (a handover)


@dataclass
class Collision:
    """One colliding geom pair in one movement: first time, deepest penetration."""

    movement: str
    time: float
    geom1: str
    geom2: str
    depth_m: float

    def to_dict(self) -> dict:
        return asdict(self)


class ContactMonitor:
    """Classifies each step's contacts; remembers every colliding pair once per movement."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        robot = set(aros_model.robot_body_ids(model).tolist())
        body = model.geom_bodyid
        self.is_robot = np.array([body[g] in robot for g in range(model.ngeom)])
        self.hand_of = np.full(model.ngeom, -1)  # 0 right hand, 1 left hand
        for k, side in enumerate(names.SIDES):
            hand = set(aros_model.ArmIndex.build(model, side).hand_bodies.tolist())
            self.hand_of[[g for g in range(model.ngeom) if body[g] in hand]] = k
        self.geom_body = body.copy()
        # The same tables as Python lists, for the per-contact rules in check().
        self._robot = self.is_robot.tolist()
        self._body = self.geom_body.tolist()
        self.names = [model.geom(g).name or f"geom{g}" for g in range(model.ngeom)]
        self.allowed_object: dict[int, int] = {}  # object body -> hand index allowed to touch
        self.carried: dict[int, set[int]] = {}  # carried object body -> extra allowed geoms
        # Per geom: whether its contacts can be collisions at all (a robot geom or a geom of a
        # carried object), and the hand allowed to touch it (-2: none).
        self._watched = self.is_robot.copy()
        self._allowed_hand = np.full(model.ngeom, -2)
        self._allowed_list = self._allowed_hand.tolist()
        self._hand_list = self.hand_of.tolist()
        # The geom pairs of the last set of contacts that check() found free of collisions
        # under the current rules, and which of them (watched, not penetrating then) must
        # still not penetrate for the set to be clear again without the rules.
        self._clear: bytes | None = None
        self._guard = np.zeros(0, dtype=int)
        self.movement = ""
        # Two arms at once: per hand index (0 right, 1 left) the movement of that arm; a
        # contact goes to the movement of the arm it touches (both: to both).
        self.by_arm: dict[int, str] | None = None
        side_of = np.full(model.ngeom, -1)
        for k, side in enumerate(names.SIDES):
            arm = aros_model.ArmIndex.build(model, side)
            bodies = set(arm.arm_bodies.tolist()) | set(arm.hand_bodies.tolist())
            side_of[[g for g in range(model.ngeom) if body[g] in bodies]] = k
        self._side_of = side_of.tolist()
        self._seen: dict[tuple[str, int, int], Collision] = {}
        self.events: list[Collision] = []

    def begin(self, movement: str, arm: int | None = None) -> None:
        """Contacts from now on belong to ``movement`` (of the arm with hand index ``arm``:
        while two arms move at once, only that arm's)."""
        self.movement = movement
        if self.by_arm is not None and arm is not None:
            self.by_arm[arm] = movement

    def pair(self, by_arm: dict[int, str]) -> None:
        """Two movements at once: each contact goes to the movement of the arm it involves."""
        self.by_arm = dict(by_arm)

    def unpair(self) -> None:
        self.by_arm = None

    def allow(self, obj_body: int, hand: int) -> None:
        """Let ``hand`` (0 right, 1 left, :data:`BOTH_HANDS`: both, a handover) touch
        ``obj_body`` (reaching for it or holding it)."""
        self.allowed_object[obj_body] = hand
        self._watch()

    def carry(self, obj_body: int, allowed_geoms: set[int]) -> None:
        """The object is carried: it may touch only the hand and ``allowed_geoms``."""
        self.carried[obj_body] = set(allowed_geoms)
        self._watch()

    def release(self, obj_body: int) -> None:
        self.carried.pop(obj_body, None)
        self._watch()

    def forbid(self, obj_body: int) -> None:
        self.allowed_object.pop(obj_body, None)
        self.carried.pop(obj_body, None)
        self._watch()

    def _watch(self) -> None:
        """The per-geom tables of the current rules (check() reads them)."""
        self._watched = self.is_robot | np.isin(self.geom_body, list(self.carried))
        hand = np.full(self.model.nbody, -2)  # per body: the hand allowed to touch it
        for obj, k in self.allowed_object.items():
            hand[obj] = k
        self._allowed_hand = hand[self.geom_body]
        self._allowed_list = self._allowed_hand.tolist()
        self._clear = None  # the rules changed: no contact set is known clear under them

    def check(self, data: mujoco.MjData) -> int:
        """Classify the current contacts (every one, every step); return the number of
        colliding contacts.

        A set of contacts found free of collisions under the current rules is that again
        at once while the geom pairs are the same as then and none of its watched contacts
        that did not penetrate then (``_guard``) penetrates now: a grip held, objects at
        rest. Otherwise one vectorised filter keeps the penetrating contacts with a robot
        geom or a carried object's geom in the pair (the only ones the rules can judge
        collisions; objects resting on the table stop here); the rules then run on those
        few with Python lists of the per-geom tables (cheaper than numpy on arrays this
        small).
        """
        if data.ncon == 0:
            return 0
        con = data.contact
        pairs = con.geom
        key = pairs.tobytes()
        if key == self._clear:
            guard = self._guard
            if not len(guard) or not (con.dist[guard] < 0).any():
                return 0
        dist = con.dist
        penetrating = dist < 0
        watched = self._watched[pairs]
        either = watched[:, 0] | watched[:, 1]
        touching = np.flatnonzero(either & penetrating)
        if len(touching) == 0:
            self._clear, self._guard = key, np.flatnonzero(either)
            return 0
        robot, hand_of, allowed = self._robot, self._hand_list, self._allowed_list
        body, carried = self._body, self.carried
        bad = 0
        for i in touching.tolist():
            a, b = int(pairs[i, 0]), int(pairs[i, 1])
            if robot[a] or robot[b]:  # allowed: a hand on the object it may touch
                ha, hb = hand_of[a], hand_of[b]
                if (ha >= 0 and allowed[b] in (ha, BOTH_HANDS)) or (
                        hb >= 0 and allowed[a] in (hb, BOTH_HANDS)):
                    continue
            else:  # no robot geom: only a carried object's contacts are judged
                ok_a, ok_b = carried.get(body[a]), carried.get(body[b])
                if (ok_a is None or b in ok_a) and (ok_b is None or a in ok_b):
                    continue
            bad += 1
            self._record(data.time, a, b, float(-dist[i]))
        if not bad:
            self._clear, self._guard = key, np.flatnonzero(either & ~penetrating)
        return bad

    def _robot_contact_ok(self, robot_geom: int, other: int) -> bool:
        """The first rule for one pair: a hand geom touching the object it may touch."""
        hand = self.hand_of[robot_geom]
        return bool(hand >= 0 and self._allowed_hand[other] in (hand, BOTH_HANDS))

    def _record(self, t: float, a: int, b: int, depth: float) -> None:
        for movement in self._movements(a, b):
            key = (movement, min(a, b), max(a, b))
            event = self._seen.get(key)
            if event is None:
                event = Collision(movement, round(float(t), 4), self.names[a], self.names[b],
                                  depth)
                self._seen[key] = event
                self.events.append(event)
            else:
                event.depth_m = max(event.depth_m, depth)

    def _movements(self, a: int, b: int) -> list[str]:
        """The movements a colliding pair belongs to: the current one; while two arms move at
        once, that of each arm in the pair, else that of the hand that carries the object in
        it, else both."""
        if self.by_arm is None:
            return [self.movement]
        arms = {self._side_of[g] for g in (a, b)} - {-1}
        if not arms:
            arms = {self.allowed_object.get(self._body[g], -1) for g in (a, b)} - {-1}
        out = [self.by_arm[k] for k in sorted(arms) if k in self.by_arm]
        return out or sorted(set(self.by_arm.values()))

    def for_movement(self, movement: str) -> list[Collision]:
        """The collisions of ``movement`` (two arms at once: those of its arm)."""
        return [e for e in self.events if e.movement == movement]


def geom_gap(model: mujoco.MjModel, data: mujoco.MjData, geoms_a, geoms_b,
             cutoff: float = 0.05) -> float:
    """Smallest signed distance between two sets of geoms at ``data``'s kinematics [m]
    (``cutoff`` when none is nearer; pairs whose bounding spheres are farther apart are
    skipped)."""
    a = np.fromiter(geoms_a, dtype=int)
    b = np.fromiter(geoms_b, dtype=int)
    if not len(a) or not len(b):
        return cutoff
    pos, rb = data.geom_xpos, model.geom_rbound
    diff = pos[a][:, None, :] - pos[b][None, :, :]  # the bounding spheres' test, all at once
    reach = rb[a][:, None] + rb[b][None, :] + cutoff
    near_a, near_b = np.nonzero(np.einsum("ijk,ijk->ij", diff, diff) < reach * reach)
    fromto = np.zeros(6)
    return min((mujoco.mj_geomDistance(model, data, i, j, cutoff, fromto)
                for i, j in zip(a[near_a].tolist(), b[near_b].tolist(), strict=True)),
               default=cutoff)


def hand_contacts(model: mujoco.MjModel, data: mujoco.MjData, hand_geoms: np.ndarray,
                  obj_body: int) -> int:
    """Number of distinct hand geoms (fingers, pads, palm) touching the object."""
    n = data.ncon
    g1, g2 = data.contact.geom1[:n], data.contact.geom2[:n]
    body = model.geom_bodyid
    touching = set()
    mask = np.zeros(model.ngeom, bool)
    mask[hand_geoms] = True
    for a, b in zip(g1, g2, strict=True):
        if mask[a] and body[b] == obj_body:
            touching.add(int(a))
        elif mask[b] and body[a] == obj_body:
            touching.add(int(b))
    return len(touching)


def relative_pose(data: mujoco.MjData, site: int, body: int) -> tuple[np.ndarray, np.ndarray]:
    """Pose of ``body`` in the frame of ``site``: position [m] and rotation matrix."""
    rs = data.site_xmat[site].reshape(3, 3)
    rb = data.xmat[body].reshape(3, 3)
    return rs.T @ (data.xpos[body] - data.site_xpos[site]), rs.T @ rb


def rotation_angle(r: np.ndarray) -> float:
    """Angle of a rotation matrix [rad]."""
    return float(np.arccos(np.clip(0.5 * (np.trace(r) - 1.0), -1.0, 1.0)))


def axis_angle_between(za: np.ndarray, zb: np.ndarray) -> float:
    """Angle between two axes [rad] (for objects symmetric about their z axis)."""
    return float(np.arccos(np.clip(np.dot(za, zb) / np.linalg.norm(za) / np.linalg.norm(zb),
                                   -1.0, 1.0)))
