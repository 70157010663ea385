"""Finding and loading the shipped MJCF assets, and named access to ARoS's model.

Assets live inside the installed package (``aros_sim.assets``) and are found relative to it,
never relative to the working directory. The description of ARoS's arms (the planner's and
the controller's) lives in :mod:`aros_sim.robot`; ``ArmIndex`` stays importable from here.
"""

from __future__ import annotations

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


def as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """A run of consecutive indices as a slice (cheaper to assign through), else as is."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


def reset_home(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Reset ``data`` to the ``home`` keyframe and compute positions."""
    key = name_to_id(model, mujoco.mjtObj.mjOBJ_KEY, names.HOME_KEY, "keyframe")
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)


def __getattr__(name: str):  # noqa: ANN202
    """``ArmIndex`` lives in :mod:`aros_sim.robot` (which imports this module)."""
    if name == "ArmIndex":
        from aros_sim.robot import ArmIndex

        return ArmIndex
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
