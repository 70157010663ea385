"""Tests of ``ARoS/ToyVehicle-v0``: primitives, spaces and action checks; planning and executing
a movement per step is in the slow tests."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from aros_sim.envs import TOY_VEHICLE_ID
from aros_sim.envs.toy_vehicle import DEFAULT_SCENARIO, STATUSES, ToyVehicleEnv, task_primitives
from aros_sim.errors import EnvError
from aros_sim.scenario import MovementSpec, Scenario, embedded_scenario


def test_primitives_of_the_default_scenario() -> None:
    prims = task_primitives(embedded_scenario(DEFAULT_SCENARIO))
    assert [p.name for p in prims] == [
        "request",
        "grasp_wheel1",
        "transport_wheel1",
        "grasp_nut1",
        "transport_nut1",
        "grasp_blue_column",
        "transport_blue_column",
        "return_home",
        "return_home_left",
        "request_nut1",
    ]
    by_name = {p.name: p.movement for p in prims}
    # the scenario's grip, not a default: it names none, so the planner chooses
    assert by_name["grasp_blue_column"].grip is None
    assert by_name["grasp_nut1"].squeeze_deg == 7.0
    assert by_name["transport_nut1"].slot == "nut1_slot"
    # each object keeps its own arm, squeeze and duration; each working arm goes home
    assert by_name["grasp_nut1"].arm == by_name["transport_nut1"].arm == "right"
    assert by_name["grasp_nut1"].squeeze_deg == 7.0
    assert by_name["transport_blue_column"].duration_s == 3.0
    assert by_name["return_home"].arm == "right" and by_name["return_home_left"].arm == "left"
    assert by_name["transport_wheel1"].panels == ()


def test_a_scenario_without_transport_has_nothing_to_assemble() -> None:
    scenario = Scenario("s", movements=(MovementSpec(type="request"),))
    with pytest.raises(EnvError, match="no transport"):
        task_primitives(scenario)


def test_spaces() -> None:
    env = gymnasium.make(TOY_VEHICLE_ID).unwrapped
    assert env.action_space == gymnasium.spaces.Discrete(10)
    assert env.observation_space.shape == (4 * 3 + 9 * 2,)
    assert env.observation_space.dtype == np.float32
    assert np.all(np.isfinite(env.observation_space.low))
    assert STATUSES == ("on_table", "in_hand", "held_by_human", "inserted")
    assert env.metadata["render_fps"] == round(1 / env.dt)


def test_invalid_actions_raise() -> None:
    env = ToyVehicleEnv()
    with pytest.raises(EnvError, match="reset"):
        env.step(0)
    env.executor = object()  # past the reset check; the action check comes first
    n = env.action_space.n
    for bad, match in ((n, "out of range"), (-1, "out of range"), (1.5, "integer"),
                       (np.array([1, 2]), "integer"), (np.nan, "integer")):  # fmt: skip
        with pytest.raises(EnvError, match=match):
            env.step(bad)


def test_registration_has_a_time_limit() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        spec = gymnasium.spec(TOY_VEHICLE_ID)
    assert spec.max_episode_steps == 40


@pytest.mark.slow
def test_the_paper_order_assembles_the_vehicle() -> None:
    # The scenario's own sequence, one primitive per step: every insertion is rewarded and
    # the episode ends when the last object is in its slot.
    env = gymnasium.make(TOY_VEHICLE_ID)
    obs, info = env.reset(seed=0)
    assert info["status"] == {"wheel1": "held_by_human", "nut1": "on_table",
                              "blue_column": "on_table"}  # fmt: skip
    assert env.observation_space.contains(obs)
    order = ["request", "grasp_wheel1", "transport_wheel1", "return_home", "request_nut1",
             "grasp_nut1", "transport_nut1", "return_home", "grasp_blue_column",
             "transport_blue_column"]  # fmt: skip
    names = env.unwrapped.primitive_names
    total, terminated = 0.0, False
    for name in order:
        assert not terminated
        obs, reward, terminated, truncated, info = env.step(names.index(name))
        assert env.observation_space.contains(obs)
        assert info["movement"]["success"], (name, info["movement"]["message"])
        total += reward
    assert terminated and info["is_success"]
    assert set(info["status"].values()) == {"inserted"}
    assert total == pytest.approx(3.0)
    env.close()


@pytest.mark.slow
def test_an_impossible_primitive_is_penalised_without_moving() -> None:
    env = ToyVehicleEnv()
    obs, _ = env.reset(seed=0)
    q = env.executor.data.qpos.copy()
    obs2, reward, terminated, _, info = env.step(env.primitive_names.index("transport_nut1"))
    assert reward == -env.failure_penalty and not terminated
    assert "does not hold" in info["movement"]["message"]
    np.testing.assert_array_equal(obs2, obs)
    np.testing.assert_array_equal(env.executor.data.qpos, q)
    env.close()


@pytest.mark.slow
def test_check_env_and_step_semantics() -> None:
    env = gymnasium.make(TOY_VEHICLE_ID).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught] == []
    env.reset(seed=0)
    names = env.primitive_names
    for name in ("request", "grasp_wheel1"):
        _, reward, _, _, info = env.step(names.index(name))
        mv = info["movement"]
        assert reward == pytest.approx(
            info["reward_insertion"] + info["reward_failure"] + info["reward_collision"]
        )
        assert (info["reward_failure"] == 0.0) == mv["success"]
        assert info["reward_collision"] == -env.collision_penalty * len(mv["collisions"])
    # The wheel is in the hand exactly when the executor judged the grasp a success.
    assert (info["status"]["wheel1"] == "in_hand") == bool(mv["grasp_success"])
    env.close()


@pytest.mark.slow
def test_async_vector_env_with_two_envs() -> None:
    envs = gymnasium.make_vec(TOY_VEHICLE_ID, num_envs=2, vectorization_mode="async")
    try:
        obs, _ = envs.reset(seed=[0, 1])
        assert obs.shape == (2, 30)
        np.testing.assert_array_equal(obs[0], obs[1])  # no jitter: the same scenario
        transport = ToyVehicleEnv().primitive_names.index("transport_nut1")  # fails at once
        obs, reward, terminated, truncated, info = envs.step(np.array([transport, transport]))
        np.testing.assert_allclose(reward, [-0.5, -0.5])
    finally:
        envs.close()


def test_rgb_array_render() -> None:
    from aros_sim.errors import RenderError
    from aros_sim.render import ensure_gl_backend

    try:
        ensure_gl_backend()
    except RenderError:
        pytest.skip("no off-screen OpenGL here")
    env = ToyVehicleEnv(render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()


def test_object_jitter_is_seeded() -> None:
    env = ToyVehicleEnv(object_jitter=0.02)

    def nut_xy(seed: int) -> np.ndarray:
        env.reset(seed=seed)
        return env.executor.data.xpos[env.executor.model.body("nut1").id][:2].copy()

    a, b, c = nut_xy(1), nut_xy(2), nut_xy(1)
    np.testing.assert_array_equal(a, c)
    assert not np.allclose(a, b)
    nominal = np.array(embedded_scenario(DEFAULT_SCENARIO).object("nut1").pos[:2])
    assert np.abs(a - nominal).max() <= 0.02 + 1e-9
    with pytest.raises(EnvError, match="object_jitter"):
        ToyVehicleEnv(object_jitter=-1.0)
    env.close()
