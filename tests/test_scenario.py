"""Scenario files: the embedded default, validation messages, and the world they build."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from aros_sim import model as aros_model
from aros_sim.errors import ScenarioError
from aros_sim.scenario import default_scenario, load_scenario, parse_scenario
from aros_sim.world import check_placement, compile_world

MINIMAL = {
    "objects": [{"name": "cube", "kind": "box", "pos": [-0.55, 0.35, 0.93],
                 "size": [0.05, 0.05, 0.06]}],
    "movements": [{"type": "reach_to_grasp", "arm": "right", "object": "cube"}],
}


def with_change(path: str, value, base=None):
    data = {k: [dict(t) for t in v] if isinstance(v, list) else v
            for k, v in (base or MINIMAL).items()}
    section, _, key = path.partition(".")
    if key:
        data[section][0][key] = value
    else:
        data[section] = value
    return data


def test_default_scenario_is_the_toy_vehicle_sequence() -> None:
    s = default_scenario()
    assert s.name == "toy_vehicle"
    assert [m.type for m in s.movements][:4] == [
        "request", "reach_to_grasp", "transport", "return_home"]
    letters = [p.split()[0] for m in s.movements for p in m.panels]
    assert letters == list("ABCDEFGHIJKL")
    assert [o.name for o in s.objects if o.held_by_human] == ["wheel1"]


def test_default_world_compiles_with_the_human_holding_the_wheel() -> None:
    s = default_scenario()
    _, model = compile_world(s)
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    check_placement(model, data, s)
    start = data.body("wheel1").xpos.copy()
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert np.linalg.norm(data.body("wheel1").xpos - start) < 2e-3  # held, not falling


@pytest.mark.parametrize(
    ("path", "value", "fragment"),
    [
        ("objects.colour", "red", "unknown key(s) colour"),
        ("objects.kind", "teapot", "objects[0].kind = 'teapot' is not allowed; allowed: wheel"),
        ("objects.pos", [0, 0], "objects[0].pos must be 3 numbers"),
        ("objects.pos", [0, float("nan"), 1], "objects[0].pos[1] must be finite"),
        ("objects.pos", [0, float("inf"), 1], "objects[0].pos[1] must be finite"),
        ("objects.size", [0.05, -0.05, 0.06], "objects[0].size[1] must be > 0"),
        ("movements.type", "dance", "movements[0].type = 'dance' is not allowed"),
        ("movements.arm", "middle", "allowed: right, left"),
        ("movements.grip", "loose", "allowed: precision, full"),
        ("movements.object", "ghost", "movements[0].object = 'ghost' is not an object"),
        ("movements", [], "at least one [[movements]]"),
        ("settings", {"duration_s": 0}, "settings.duration_s must be > 0"),
        ("settings", {"duration_s": -1.0}, "settings.duration_s must be > 0"),
        ("settings", {"solver": "fastest"}, "allowed: ours, paper"),
        ("settings", {"speed": 2}, "[settings]: unknown key(s) speed"),
        ("settings", {"tb": 1.5}, "settings.tb must be in (0, 1)"),
    ],
)
def test_invalid_fields_are_named(path: str, value, fragment: str) -> None:
    with pytest.raises(ScenarioError) as err:
        parse_scenario(with_change(path, value), "t")
    assert fragment in str(err.value)


def test_transport_needs_a_known_slot() -> None:
    base = {"objects": MINIMAL["objects"],
            "movements": [{"type": "transport", "object": "cube", "slot": "roof_slot"}]}
    with pytest.raises(ScenarioError, match="roof_slot.*allowed: wheel1_slot"):
        parse_scenario(base, "t")
    base["movements"][0].pop("slot")
    with pytest.raises(ScenarioError, match="exactly one of slot or pos"):
        parse_scenario(base, "t")


def test_unknown_top_level_key_and_bad_toml(tmp_path) -> None:
    with pytest.raises(ScenarioError, match="unknown key.*robots"):
        parse_scenario({**MINIMAL, "robots": 2}, "t")
    bad = tmp_path / "bad.toml"
    bad.write_text("[[objects]\nname = 1\n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "missing.toml")


def test_scenario_objects_and_obstacles_enter_the_world() -> None:
    data = with_change("obstacles", [{"name": "crate", "kind": "box", "pos": [-0.5, 0.3, 1.1],
                                      "size": [0.1, 0.1, 0.2], "euler_deg": [0, 0, 30]}])
    s = parse_scenario(data, "t")
    _, model = compile_world(s)
    assert model.body("cube").jntnum == 1 and model.body("crate").jntnum == 0
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "wheel1") < 0  # defaults removed
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, "human_hold") < 0
    yaw = 2 * math.degrees(math.atan2(model.body("crate").quat[3], model.body("crate").quat[0]))
    assert yaw == pytest.approx(30.0)


def test_objects_inside_obstacles_or_the_table_are_rejected() -> None:
    inside = with_change("obstacles", [{"name": "crate", "kind": "box", "pos": [-0.55, 0.35, 0.95],
                                        "size": [0.2, 0.2, 0.1]}])
    s = parse_scenario(inside, "t")
    _, model = compile_world(s)
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    with pytest.raises(ScenarioError, match="'cube' starts inside"):
        check_placement(model, data, s)
    sunk = parse_scenario(with_change("objects.pos", [-0.55, 0.35, 0.80]), "t")
    _, model = compile_world(sunk)
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    with pytest.raises(ScenarioError, match="inside"):
        check_placement(model, data, sunk)
