"""Symbolic forward kinematics of a kinematic tree, read from an ``MjModel``.

The tree is the set of bodies below the topmost body that carries a driven joint (an arm
chain with its finger subchains). Every body pose is computed exactly as ``mj_kinematics``
does: ``body_pos``/``body_quat`` relative to the parent, then each hinge (about ``jnt_axis``
through ``jnt_pos``) or slide joint, with the joint value taken relative to ``qpos0``.
Joints of the tree that are not driven stay at ``qpos0``, or where given at their value in a
model posture (``qpos``: e.g. a hand the planner does not drive, curled in the start
keyframe). The tree's root must hang from a body that does not move (no joints between it
and the world).

Units: metres and radians (slide joints: metres).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import mujoco
import numpy as np

from planners.errors import InvalidInputError, UnknownNameError


def quat_to_mat(quat: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def _axis_angle(axis: np.ndarray, angle: Any) -> Any:
    """Rotation matrix about a constant unit ``axis`` by a symbolic ``angle`` (Rodrigues)."""
    k = ca.DM([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return ca.DM.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * (k @ k)


def name_to_id(model: mujoco.MjModel, obj: mujoco.mjtObj, kind: str, name: str) -> int:
    """Id of a named model element, or :class:`UnknownNameError` listing the existing names."""
    idx = mujoco.mj_name2id(model, obj, name)
    if idx < 0:
        count = {
            mujoco.mjtObj.mjOBJ_JOINT: model.njnt, mujoco.mjtObj.mjOBJ_BODY: model.nbody,
            mujoco.mjtObj.mjOBJ_SITE: model.nsite, mujoco.mjtObj.mjOBJ_GEOM: model.ngeom,
        }[obj]
        names = [mujoco.mj_id2name(model, obj, i) for i in range(count)]
        raise UnknownNameError(kind, name, [n for n in names if n])
    return idx


@dataclass(frozen=True)
class Frame:
    """A point (and orientation) fixed to a body: ``p_world = p_body + R_body @ offset``.

    Attributes:
        body: Body id in the model.
        offset: Position in the body frame [m], shape (3,).
        rotation: Orientation in the body frame, 3x3.
    """

    body: int
    offset: np.ndarray
    rotation: np.ndarray


class TreeKinematics:
    """CasADi forward kinematics of the bodies moved by ``joint_names``.

    Args:
        model: The MuJoCo model (read once; later changes to it are not seen).
        joint_names: The driven hinge/slide joints, in the order of the vector ``q``.
        qpos: A model posture (``nq`` values) holding the tree's joints that are not driven
            (hinge, slide and ball joints); None: ``qpos0``.
    """

    def __init__(self, model: mujoco.MjModel, joint_names: Sequence[str],
                 qpos: np.ndarray | None = None) -> None:
        self.joint_names = tuple(joint_names)
        self.joint_ids = tuple(
            name_to_id(model, mujoco.mjtObj.mjOBJ_JOINT, "joint", n) for n in self.joint_names)
        allowed = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        for n, j in zip(self.joint_names, self.joint_ids, strict=True):
            if int(model.jnt_type[j]) not in allowed:
                raise InvalidInputError(f"joint {n!r} is not a hinge or slide joint")
        self._model = model
        self.model = model
        driven_bodies = {int(model.jnt_bodyid[j]) for j in self.joint_ids}
        depth = {b: self._depth(b) for b in driven_bodies}
        root = min(driven_bodies, key=depth.__getitem__)
        self.bodies = tuple(b for b in range(model.nbody) if self._is_below(b, root))
        missing = driven_bodies - set(self.bodies)
        if missing:
            names = [model.body(b).name for b in missing]
            raise InvalidInputError(f"joints on bodies {names} are not below the tree root "
                                    f"{model.body(root).name!r}: not one kinematic tree")
        parent = int(model.body_parentid[root])
        anc = parent
        while anc != 0:
            if model.body_jntnum[anc] > 0:
                raise InvalidInputError(f"body {model.body(anc).name!r} above the tree root "
                                        "has joints: only fixed-base trees are supported")
            anc = int(model.body_parentid[anc])
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        self.base_pos = data.xpos[parent].copy()
        self.base_rot = data.xmat[parent].reshape(3, 3).copy()
        self.root = root
        self.n = len(self.joint_ids)
        self._index = {j: i for i, j in enumerate(self.joint_ids)}
        self._held = self._held_joints(qpos)

    def _held_joints(self, qpos: np.ndarray | None) -> dict[int, np.ndarray]:
        """The undriven joints of the tree that ``qpos`` holds away from ``qpos0``: their
        value relative to it (a ball joint: its quaternion)."""
        if qpos is None:
            return {}
        m = self._model
        qpos = np.asarray(qpos, dtype=float).ravel()
        if qpos.shape != (m.nq,) or not np.all(np.isfinite(qpos)):
            raise InvalidInputError(f"qpos must be {m.nq} finite values (the model's nq), "
                                    f"got shape {qpos.shape}")
        held = {}
        for b in self.bodies:
            for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
                if j in self._index:
                    continue
                a = int(m.jnt_qposadr[j])
                if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_BALL):
                    norm = np.linalg.norm(qpos[a:a + 4])
                    if norm == 0:
                        raise InvalidInputError(f"qpos[{a}:{a + 4}]: the quaternion of ball "
                                                f"joint {m.joint(j).name!r} is zero")
                    if not np.array_equal(qpos[a:a + 4], m.qpos0[a:a + 4]):
                        held[j] = qpos[a:a + 4] / norm
                elif qpos[a] != m.qpos0[a]:
                    held[j] = np.array([qpos[a] - m.qpos0[a]])
        return held

    def _depth(self, b: int) -> int:
        d = 0
        while b != 0:
            b, d = int(self._model.body_parentid[b]), d + 1
        return d

    def _is_below(self, b: int, root: int) -> bool:
        while b != 0:
            if b == root:
                return True
            b = int(self._model.body_parentid[b])
        return False

    def body_poses(self, q: Any) -> dict[int, tuple[Any, Any]]:
        """World poses ``{body id: (position 3x1, rotation 3x3)}`` of every body of the tree.

        Args:
            q: Driven joint values [rad or m], a CasADi column of length ``n``.
        """
        m = self._model
        poses: dict[int, tuple[Any, Any]] = {}
        for b in self.bodies:
            pp, pr = ((ca.DM(self.base_pos), ca.DM(self.base_rot)) if b == self.root
                      else poses[int(m.body_parentid[b])])
            pos = pp + pr @ ca.DM(m.body_pos[b])
            rot = pr @ ca.DM(quat_to_mat(m.body_quat[b]))
            for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
                if j in self._index:
                    val = q[self._index[j]] - m.qpos0[m.jnt_qposadr[j]]
                elif j in self._held:  # an undriven joint held by the posture given
                    val = self._held[j]
                    if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_BALL):
                        anchor = pos + rot @ ca.DM(m.jnt_pos[j])
                        rot = rot @ ca.DM(quat_to_mat(val))
                        pos = anchor - rot @ ca.DM(m.jnt_pos[j])
                        continue
                    val = float(val[0])
                else:
                    continue  # undriven joints at qpos0: identity
                axis = m.jnt_axis[j] / np.linalg.norm(m.jnt_axis[j])
                if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE):
                    anchor = pos + rot @ ca.DM(m.jnt_pos[j])
                    rot = rot @ _axis_angle(axis, val)
                    pos = anchor - rot @ ca.DM(m.jnt_pos[j])
                else:
                    pos = pos + rot @ ca.DM(axis) * val
            poses[b] = (pos, rot)
        return poses

    def site_frame(self, name: str) -> Frame:
        """The :class:`Frame` of a site of the tree."""
        s = name_to_id(self._model, mujoco.mjtObj.mjOBJ_SITE, "site", name)
        return self._frame(int(self._model.site_bodyid[s]), self._model.site_pos[s],
                           quat_to_mat(self._model.site_quat[s]), f"site {name!r}")

    def joint_anchor(self, name: str) -> Frame:
        """The :class:`Frame` at a joint's anchor point (``jnt_pos`` in its body)."""
        j = name_to_id(self._model, mujoco.mjtObj.mjOBJ_JOINT, "joint", name)
        return self._frame(int(self._model.jnt_bodyid[j]), self._model.jnt_pos[j], np.eye(3),
                           f"joint {name!r}")

    def _frame(self, body: int, offset: np.ndarray, rot: np.ndarray, what: str) -> Frame:
        if body not in self.bodies and body != int(self._model.body_parentid[self.root]):
            raise InvalidInputError(f"{what} is not on the kinematic tree below "
                                    f"{self._model.body(self.root).name!r}")
        return Frame(body, np.array(offset, dtype=float), np.array(rot, dtype=float))

    def frame_pose(self, poses: dict[int, tuple[Any, Any]], frame: Frame) -> tuple[Any, Any]:
        """World position (3x1) and rotation (3x3) of ``frame`` given :meth:`body_poses`."""
        if frame.body in poses:
            pos, rot = poses[frame.body]
        else:  # the fixed parent of the root
            pos, rot = ca.DM(self.base_pos), ca.DM(self.base_rot)
        return pos + rot @ ca.DM(frame.offset), rot @ ca.DM(frame.rotation)

    def function(self, frames: Sequence[Frame], name: str = "fk") -> ca.Function:
        """A numeric/symbolic ``ca.Function`` q -> (positions 3xk, rotations 3x3k) of frames."""
        q = ca.SX.sym("q", self.n)
        poses = self.body_poses(q)
        out = [self.frame_pose(poses, f) for f in frames]
        return ca.Function(name, [q], [ca.horzcat(*[p for p, _ in out]),
                                       ca.horzcat(*[r for _, r in out])])
