"""Finding and loading the shipped MJCF assets, and named access to ARoS's model.

Assets live inside the installed package (``aros_sim.assets``) and are found relative to it,
never relative to the working directory.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

from aros_sim import names
from aros_sim.errors import ModelError


def assets_dir() -> Path:
    """The folder holding ``aros.xml``, ``scene.xml`` and ``objects/``: the installed
    ``aros_sim.assets`` package, or in a source checkout used without an install (on
    ``PYTHONPATH``) the repository's ``assets/`` folder that the package is built from."""
    try:
        return Path(str(resources.files("aros_sim.assets")))
    except ModuleNotFoundError:
        source = Path(__file__).resolve().parent.parent / "assets"
        if (source / "aros.xml").is_file():
            return source
        raise ModelError("the ARoS assets are missing: install the package "
                         "(pip install -e .) or run from a source checkout") from None


def robot_xml() -> Path:
    return assets_dir() / "aros.xml"


def scene_xml() -> Path:
    return assets_dir() / "scene.xml"


def load_robot() -> mujoco.MjModel:
    """ARoS alone (no world)."""
    return mujoco.MjModel.from_xml_path(str(robot_xml()))


def load_scene() -> mujoco.MjModel:
    """The toy-vehicle scene with ARoS, as shipped."""
    return mujoco.MjModel.from_xml_path(str(scene_xml()))


def load_scene_spec() -> mujoco.MjSpec:
    """The toy-vehicle scene as an editable MjSpec (for scenarios)."""
    return mujoco.MjSpec.from_file(str(scene_xml()))


def name_to_id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str, what: str) -> int:
    """Id of a named element, or a :class:`ModelError` that lists what does exist."""
    idx = mujoco.mj_name2id(model, obj, name)
    if idx < 0:
        count = {
            mujoco.mjtObj.mjOBJ_JOINT: model.njnt,
            mujoco.mjtObj.mjOBJ_ACTUATOR: model.nu,
            mujoco.mjtObj.mjOBJ_SITE: model.nsite,
            mujoco.mjtObj.mjOBJ_BODY: model.nbody,
            mujoco.mjtObj.mjOBJ_CAMERA: model.ncam,
            mujoco.mjtObj.mjOBJ_GEOM: model.ngeom,
        }.get(obj, 0)
        available = [mujoco.mj_id2name(model, obj, i) for i in range(count)]
        available = [a for a in available if a]
        shown = ", ".join(available[:40]) + (" ..." if len(available) > 40 else "")
        raise ModelError(f"{what} '{name}' does not exist. Available: {shown}")
    return idx


def check_side(side: str) -> str:
    if side not in names.SIDES:
        raise ModelError(f"arm '{side}' does not exist; allowed: {', '.join(names.SIDES)}")
    return side


@dataclass(frozen=True)
class ArmIndex:
    """Indices of one arm and hand in a model, resolved once.

    Attributes:
        qpos: qpos addresses of the 7 arm joints.
        dof: dof addresses of the 7 arm joints.
        hand_qpos: qpos addresses of the hand joints (spread x2, prox/dist x3).
        hand_dof: dof addresses of the hand joints.
        arm_act: actuator ids of the 7 arm motors.
        hand_act: actuator ids of spread, f1, f2, f3.
        palm_site: site id of ``<side>_palm``.
        tip_sites: site ids of the three fingertips.
        hand_bodies: body ids of the hand and its finger links.
        arm_bodies: body ids of links 1-7.
        lower: lower arm joint limits [rad].
        upper: upper arm joint limits [rad].
        torque_limit: arm motor torque limits [N m].
    """

    side: str
    qpos: np.ndarray
    dof: np.ndarray
    hand_qpos: np.ndarray
    hand_dof: np.ndarray
    arm_act: np.ndarray
    hand_act: np.ndarray
    palm_site: int
    tip_sites: np.ndarray
    hand_bodies: np.ndarray
    arm_bodies: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    torque_limit: np.ndarray

    @classmethod
    def build(cls, model: mujoco.MjModel, side: str) -> ArmIndex:
        check_side(side)
        J = mujoco.mjtObj.mjOBJ_JOINT
        jids = [name_to_id(model, J, n, "joint") for n in names.arm_joints(side)]
        hids = [name_to_id(model, J, n, "joint") for n in names.hand_joints(side)]
        A = mujoco.mjtObj.mjOBJ_ACTUATOR
        arm_act = [name_to_id(model, A, n, "actuator") for n in names.arm_actuators(side)]
        hand_act = [name_to_id(model, A, n, "actuator") for n in names.hand_actuators(side)]
        S = mujoco.mjtObj.mjOBJ_SITE
        B = mujoco.mjtObj.mjOBJ_BODY
        hand_root = name_to_id(model, B, names.hand_body(side), "body")
        hand_bodies = [b for b in range(model.nbody) if _descends(model, b, hand_root)]
        arm_bodies = [name_to_id(model, B, f"{side}_link{i}", "body") for i in range(1, 8)]
        return cls(
            side=side,
            qpos=np.array([model.jnt_qposadr[j] for j in jids]),
            dof=np.array([model.jnt_dofadr[j] for j in jids]),
            hand_qpos=np.array([model.jnt_qposadr[j] for j in hids]),
            hand_dof=np.array([model.jnt_dofadr[j] for j in hids]),
            arm_act=np.array(arm_act),
            hand_act=np.array(hand_act),
            palm_site=name_to_id(model, S, f"{side}_palm", "site"),
            tip_sites=np.array([name_to_id(model, S, n, "site")
                                for n in names.fingertip_sites(side)]),
            hand_bodies=np.array(hand_bodies),
            arm_bodies=np.array(arm_bodies),
            lower=model.jnt_range[jids, 0].copy(),
            upper=model.jnt_range[jids, 1].copy(),
            torque_limit=model.actuator_ctrlrange[arm_act, 1].copy(),
        )


def _descends(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return root == 0


def robot_body_ids(model: mujoco.MjModel) -> np.ndarray:
    """Every body of ARoS (the ``aros`` root and its descendants)."""
    root = name_to_id(model, mujoco.mjtObj.mjOBJ_BODY, names.ROOT_BODY, "body")
    return np.array([b for b in range(model.nbody) if _descends(model, b, root)])


def reset_home(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Reset ``data`` to the ``home`` keyframe and compute positions."""
    key = name_to_id(model, mujoco.mjtObj.mjOBJ_KEY, names.HOME_KEY, "keyframe")
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
