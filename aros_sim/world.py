"""Building a scenario's world: the shipped scene with the scenario's objects and obstacles.

The toy-vehicle objects of ``scene.xml`` are removed and the scenario's own objects (free
bodies) and obstacles (static primitives) are added through MjSpec, so the compiled model is
exactly what the scenario describes. The human partner's ``human_hold`` weld is pointed at the
object the human holds, or removed when none is.
"""

from __future__ import annotations

import mujoco
import numpy as np

from aros_sim import model as aros_model
from aros_sim import names
from aros_sim.errors import ScenarioError
from aros_sim.objects import add_object, euler_deg_to_quat, shape_for
from aros_sim.scenario import Scenario

TABLE_TOP_Z = 0.900
_RESERVED = {"aros", "table", "base", "human", "human_hand", "world"}


def build_spec(scenario: Scenario) -> mujoco.MjSpec:
    """The scenario's world as an MjSpec (compile it with ``spec.compile()``)."""
    spec = aros_model.load_scene_spec()
    for name in names.OBJECT_BODIES:
        body = spec.body(name)
        if body is not None:
            spec.delete(body)
    for geom in list(spec.geoms):
        if "_chock" in geom.name:
            spec.delete(geom)
    for item in (*scenario.objects, *scenario.obstacles):
        if item.name in _RESERVED or spec.body(item.name) is not None:
            raise ScenarioError(f"object name '{item.name}' is taken by the scene; "
                                f"reserved: {', '.join(sorted(_RESERVED))}")
    for o in scenario.objects:
        shape = shape_for(o.kind, o.size, o.mass, color=o.name.split("_")[0])
        add_object(spec, shape, o.name, o.pos, euler_deg_to_quat(o.euler_deg))
    for ob in scenario.obstacles:
        shape = shape_for(ob.kind, ob.size)
        add_object(spec, shape, ob.name, ob.pos, euler_deg_to_quat(ob.euler_deg), free=False)
    weld = spec.equality(names.HUMAN_HOLD)
    if weld is not None:
        spec.delete(weld)
    held = [o for o in scenario.objects if o.held_by_human]
    if held:  # the human's hand holds the object from its far side; released by the executor
        spec.body(names.HUMAN_HAND).pos = list(np.asarray(held[0].pos) + [-0.09, 0.0, 0.0])
    requested = {mv.object for mv in scenario.movements if mv.type == "request" and mv.object}
    for o in scenario.objects:
        if o.held_by_human or o.name in requested:
            # off until the partner takes the piece (its pose in the hand is set then)
            spec.add_equality(
                name=partner_weld(o), type=mujoco.mjtEq.mjEQ_WELD, name1=names.HUMAN_HAND,
                name2=o.name, objtype=mujoco.mjtObj.mjOBJ_BODY, active=o.held_by_human,
                solref=[0.01, 1.0],
            )
    return spec


def partner_weld(obj) -> str:
    """The name of the weld by which the partner's hand holds the object ``obj`` (an
    :class:`~aros_sim.scenario.ObjectSpec`): ``human_hold`` for the one it holds at the start,
    ``human_hold_<name>`` for one it fetches when a request names it."""
    return names.HUMAN_HOLD if obj.held_by_human else f"{names.HUMAN_HOLD}_{obj.name}"


def compile_world(scenario: Scenario) -> tuple[mujoco.MjSpec, mujoco.MjModel]:
    spec = build_spec(scenario)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise ScenarioError(f"the scenario's world does not compile: {exc}") from None
    return spec, model


def check_placement(model: mujoco.MjModel, data: mujoco.MjData, scenario: Scenario) -> None:
    """Reject objects that start inside the table, the base, obstacles or each other."""
    mujoco.mj_forward(model, data)
    movable = {o.name for o in scenario.objects}
    robot = set(aros_model.robot_body_ids(model).tolist())
    for c in data.contact[: data.ncon]:
        if c.dist > -2e-3:  # resting contact
            continue
        b1 = model.body(model.geom_bodyid[c.geom1]).name
        b2 = model.body(model.geom_bodyid[c.geom2]).name
        if b1 in movable or b2 in movable:
            obj, other = (b1, b2) if b1 in movable else (b2, b1)
            what = "the robot" if model.geom_bodyid[c.geom2 if obj == b1 else c.geom1] in robot \
                else f"'{other or model.geom(c.geom2).name}'"
            raise ScenarioError(f"objects: '{obj}' starts inside {what} "
                                f"(penetration {-c.dist * 1000:.1f} mm)")
    for o in scenario.objects:
        if o.pos[2] < TABLE_TOP_Z - 0.05 and not o.held_by_human:
            raise ScenarioError(f"objects: '{o.name}' pos z = {o.pos[2]} is below the table top "
                                f"({TABLE_TOP_Z} m)")
