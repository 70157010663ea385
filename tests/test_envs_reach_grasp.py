"""Tests of ``ARoS/ReachGrasp-v0``: registration, spaces, the Gymnasium checker, determinism,
invalid actions, contacts and vectorisation."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from aros_sim.envs import REACH_GRASP_ID, register_envs
from aros_sim.envs.reach_grasp import ReachGraspEnv
from aros_sim.errors import EnvError, RenderError


@pytest.fixture(scope="module")
def env() -> ReachGraspEnv:
    e = ReachGraspEnv()
    yield e
    e.close()


def _gl_available() -> bool:
    from aros_sim.render import ensure_gl_backend

    try:
        ensure_gl_backend()
    except RenderError:
        return False
    return True


def test_register_envs_is_idempotent() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "Overriding environment ..." would be a warning
        register_envs()
        register_envs()
    assert REACH_GRASP_ID in gymnasium.registry
    assert gymnasium.spec(REACH_GRASP_ID).max_episode_steps == 300


def test_module_qualified_id_makes_the_env_in_a_fresh_interpreter() -> None:
    # Gymnasium 1.x does not load the gymnasium.envs entry point; "module:id" imports it.
    code = (
        "import gymnasium; env = gymnasium.make('aros_sim.envs:ARoS/ReachGrasp-v0'); "
        "obs, _ = env.reset(seed=1); print(obs.shape)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "(54,)"


def test_spaces_and_observation_bounds(env: ReachGraspEnv) -> None:
    assert env.action_space.shape == (11,) and env.action_space.dtype == np.float32
    assert env.observation_space.shape == (54,) and env.observation_space.dtype == np.float32
    assert np.all(np.isfinite(env.observation_space.low))
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    # Joint angles are the park posture, targets equal the measured posture.
    np.testing.assert_allclose(obs[22:33], obs[0:11], atol=1e-6)
    # The object is inside the randomisation region, resting on the table.
    pos, _ = env.object_pose()
    region = env.object_region
    assert region[0, 0] <= pos[0] <= region[0, 1] and region[1, 0] <= pos[1] <= region[1, 1]
    np.testing.assert_allclose(info["object_xy"], pos[:2], atol=1e-9)
    # The object relative to the palm, in the palm frame, maps back to its world position.
    rot = env.data.site_xmat[env.arm.palm_site].reshape(3, 3)
    world = obs[33:36] + rot @ obs[42:45]
    np.testing.assert_allclose(world, pos, atol=1e-5)  # float32 rounding of ~1 m values


def test_the_action_layout_is_read_from_the_robot_description(env: ReachGraspEnv) -> None:
    # The action's joints are the arm's (names contract) and those the hand's servos drive;
    # the observation's angles read exactly those joints, by name.
    from aros_sim import names

    lay = env.layout
    assert lay.arm_joints == names.arm_joints("right")
    assert lay.hand_joints == ("right_f1_spread", "right_f1_prox", "right_f2_prox",
                               "right_f3_prox")
    assert lay.n == env.action_space.shape[0] and lay.step.shape == (lay.n,)
    obs, _ = env.reset(seed=5)
    qpos = [env.data.joint(j).qpos[0] for j in lay.arm_joints + lay.hand_joints]
    np.testing.assert_allclose(obs[: lay.n], qpos, atol=1e-6)  # float32 rounding
    assert set(env.object_geoms()).isdisjoint(env.robot_geoms())
    assert env.model.geom_bodyid[env.object_geoms()].tolist() == [env.object_body]


def test_metadata_render_fps_matches_dt() -> None:
    for frame_skip, fps in ((10, 50), (25, 20)):
        e = ReachGraspEnv(frame_skip=frame_skip)
        assert e.dt == pytest.approx(0.002 * frame_skip)
        assert e.metadata["render_fps"] == fps == round(1 / e.dt)
        e.close()
    assert ReachGraspEnv.metadata["render_fps"] == 50  # the class default is not mutated


def test_check_env_passes_without_warnings() -> None:
    e = gymnasium.make(REACH_GRASP_ID).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(e, skip_render_check=not _gl_available())
    assert [str(w.message) for w in caught] == []
    e.close()


def test_rgb_array_render_size() -> None:
    if not _gl_available():
        pytest.skip("no off-screen OpenGL here")
    e = ReachGraspEnv(render_mode="rgb_array", width=160, height=120)
    e.reset(seed=0)
    frame = e.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 0
    e.close()


def test_human_render_needs_a_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(EnvError, match="display"):
        ReachGraspEnv(render_mode="human")


def _rollout(env: ReachGraspEnv, seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    observations, rewards = [obs], []
    for _ in range(n):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards)


def test_same_seed_gives_an_identical_rollout(env: ReachGraspEnv) -> None:
    other = ReachGraspEnv()
    obs_a, rew_a = _rollout(env, 7, 40)
    obs_b, rew_b = _rollout(other, 7, 40)
    # Bit-identical: MuJoCo is deterministic given identical inputs and a reset warm start.
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    obs_c, _ = _rollout(env, 8, 0)
    assert not np.array_equal(obs_a[0], obs_c[0])  # another seed places the object elsewhere
    other.close()


def test_same_seed_same_rollout_with_obstacles_after_other_episodes() -> None:
    # Obstacles are drawn from the seeded generator too, and nothing leaks from one episode to
    # the next: a rollout after two other episodes equals the one from a fresh env.
    a, b = ReachGraspEnv(n_obstacles=2), ReachGraspEnv(n_obstacles=2)
    _rollout(a, 1, 30)
    _rollout(a, 2, 30)
    obs_a, rew_a = _rollout(a, 5, 30)
    obs_b, rew_b = _rollout(b, 5, 30)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    a.close()
    b.close()


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (np.zeros(10), r"shape \(11,\)"),
        (np.zeros((1, 11)), r"shape \(11,\)"),
        (np.r_[np.zeros(10), np.nan], r"non-finite values at indices \[10\]"),
        (np.r_[np.inf, np.zeros(10)], r"non-finite values at indices \[0\]"),
    ],
)
def test_invalid_actions_raise(env: ReachGraspEnv, action: np.ndarray, match: str) -> None:
    env.reset(seed=0)
    with pytest.raises(EnvError, match=match):
        env.step(action)


def test_actions_move_targets_by_bounded_increments(env: ReachGraspEnv) -> None:
    obs, _ = env.reset(seed=0)
    start = env.joint_targets
    action = np.zeros(11, dtype=np.float32)
    action[3] = 5.0  # clipped to 1
    action[8] = -0.5
    env.step(action)
    expected = start.copy()
    expected[3] += env.step_size[3]
    expected[8] += -0.5 * env.step_size[8]
    np.testing.assert_allclose(env.joint_targets, expected, atol=1e-12)
    # The PD tracks the ramped arm target within a few milliradians after a short settle.
    for _ in range(10):
        env.step(np.zeros(11, dtype=np.float32))
    q = env.data.qpos[env.arm.qpos]
    np.testing.assert_allclose(q, expected[:7], atol=5e-3)


def test_reset_options_fix_the_object_pose(env: ReachGraspEnv) -> None:
    _, info = env.reset(seed=0, options={"object_xy": (-0.6, 0.5), "object_yaw": 0.3})
    pos, quat = env.object_pose()
    np.testing.assert_allclose(pos[:2], (-0.6, 0.5), atol=1e-9)
    assert info["object_yaw"] == 0.3
    with pytest.raises(EnvError, match="unknown reset option"):
        env.reset(options={"object_pos": (0, 0)})
    with pytest.raises(EnvError, match="object_xy"):
        env.reset(options={"object_xy": (0.0, np.nan)})


def test_contact_with_an_obstacle_terminates_with_a_penalty() -> None:
    e = ReachGraspEnv(n_obstacles=1)
    obs, _ = e.reset(seed=0)
    assert obs.shape == (57,) and e.observation_space.contains(obs)
    # Move the obstacle onto the palm: the next step sees the hand touching it.
    palm = e.data.site_xpos[e.arm.palm_site].copy()
    e.data.mocap_pos[e._obstacle_mocap[0]] = palm
    _, reward, terminated, truncated, info = e.step(np.zeros(11, dtype=np.float32))
    assert info["collision"] and terminated and not truncated
    assert info["reward_collision"] == -e.collision_penalty
    assert reward == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")))
    e.close()


def test_finger_contact_flags_see_the_object(env: ReachGraspEnv) -> None:
    env.reset(seed=0)
    m, d = env.model, env.data
    # Put the object against finger 3's distal pad (kinematics only) and classify contacts.
    pad = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "right_f3_pad")
    qa = env._object_qpos
    d.qpos[qa : qa + 3] = d.geom_xpos[pad]
    mujoco.mj_forward(m, d)
    env._classify_contacts()
    np.testing.assert_array_equal(env._flags, (0.0, 0.0, 1.0))


def test_async_vector_env_with_two_envs() -> None:
    envs = gymnasium.make_vec(REACH_GRASP_ID, num_envs=2, vectorization_mode="async")
    try:
        obs, _ = envs.reset(seed=[1, 2])
        assert obs.shape == (2, 54) and obs.dtype == np.float32
        assert not np.array_equal(obs[0], obs[1])
        for _ in range(3):
            obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        assert reward.shape == (2,) and "reward_reach" in info
    finally:
        envs.close()
    # The same seed in a single env reproduces the vector env's first observation, also in
    # "spawn" workers (which rebuild the env from its pickled spec, not from a forked registry).
    single = ReachGraspEnv()
    first, _ = single.reset(seed=1)
    envs = gymnasium.make_vec(
        REACH_GRASP_ID, num_envs=2, vectorization_mode="async", vector_kwargs={"context": "spawn"}
    )
    try:
        obs, _ = envs.reset(seed=[1, 2])
        np.testing.assert_array_equal(obs[0], first)
    finally:
        envs.close()
        single.close()


def test_native_pd_tracks_like_the_python_controller() -> None:
    # The same smooth action sequence through both controllers: the MuJoCo-side PD (no
    # Coriolis compensation, implicit damping) stays within a few mrad of ArmController.
    rng = np.random.default_rng(0)
    actions = np.clip(np.cumsum(rng.normal(0.0, 0.1, (60, 11)), axis=0), -1, 1)
    postures = {}
    for kind in ("python", "native"):
        e = ReachGraspEnv(controller=kind, terminate_on_collision=False)
        e.reset(seed=0)
        postures[kind] = np.array([e.step(a.astype(np.float32))[0][:7] for a in actions])
        e.close()
    np.testing.assert_allclose(postures["native"], postures["python"], atol=5e-3)
    with pytest.raises(EnvError, match="controller 'pid'"):
        ReachGraspEnv(controller="pid")


def _palm_down_ik(env: ReachGraspEnv, q: np.ndarray, palm: np.ndarray) -> tuple[np.ndarray, float]:
    """Test helper: damped least squares on MuJoCo's Jacobians for a palm position with the
    palm z axis pointing down (no obstacles, no human-likeness: fixed test postures only)."""
    m, d = env.model, mujoco.MjData(env.model)
    d.qpos[:] = env.data.qpos
    site, dof = env.arm.palm_site, env.arm.dof
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    q = q.copy()
    err = np.inf
    for _ in range(300):
        d.qpos[env.arm.qpos] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, jp, jr, site)
        z = d.site_xmat[site].reshape(3, 3)[:, 2]
        e = np.concatenate([palm - d.site_xpos[site], 0.3 * np.cross(z, (0.0, 0.0, -1.0))])
        err = float(np.linalg.norm(e))
        if err < 1e-6:
            break
        jac = np.vstack([jp[:, dof], 0.3 * jr[:, dof]])
        dq = jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(6), e)
        q = np.clip(q + np.clip(dq, -0.2, 0.2), env.arm.lower, env.arm.upper)
    return q, err


def test_a_scripted_top_grasp_lifts_the_object_and_succeeds() -> None:
    # Fixed IK postures (high, pre-grasp 16 cm above the object, grasp 7.5 cm above its centre,
    # palm facing down) tracked through the env's own actions: the physics, the grasp flags,
    # the lift and the success hold must all work for a demonstration to be able to succeed.
    # The joint-space transit to the pre-grasp may brush the table (no planner here), so
    # collisions are checked from the pre-grasp on.
    env = ReachGraspEnv(object_size=(0.06, 0.12), terminate_on_collision=False)
    env.reset(seed=0, options={"object_xy": (-0.6, 0.5), "object_yaw": 0.0})
    pos, _ = env.object_pose()
    q0 = np.array((-1.0, -1.0, 1.0, -1.5, -1.5, -1.2, 0.8))  # an IK start, elbow down
    q_high, err_high = _palm_down_ik(env, q0, pos + (0.1, -0.1, 0.35))
    q_pre, err_pre = _palm_down_ik(env, q_high, pos + (0, 0, 0.16))
    q_grasp, err_grasp = _palm_down_ik(env, q_pre, pos + (0, 0, 0.075))
    q_lift, err_lift = _palm_down_ik(env, q_grasp, pos + (0, 0, 0.175))
    assert max(err_high, err_pre, err_grasp, err_lift) < 1e-4

    def track(q_arm: np.ndarray, fingers: float, steps: int, speed: float = 1.0) -> dict:
        info: dict = {}
        for _ in range(steps):
            ref = np.concatenate([q_arm, [0.0, fingers, fingers, fingers]])
            action = np.clip(speed * (ref - env.joint_targets) / env.step_size, -1, 1)
            _, _, terminated, _, info = env.step(action.astype(np.float32))
            collisions.append(info["collision"])
            if terminated:
                break
        return info

    collisions: list[bool] = []
    track(q_high, 0.35, 100)
    track(q_pre, 0.35, 60)
    collisions.clear()
    info = track(q_grasp, 0.35, 60)
    assert info["distance"] < 0.04 and not info["finger_contacts"].any()
    info = track(q_grasp, 1.6, 40)
    assert info["grasped"] and info["finger_contacts"].all()
    info = track(q_lift, 1.6, 120, speed=0.3)
    assert info["is_success"] and info["lift"] >= env.lift_height
    assert not any(collisions)
    assert info["reward_success"] == env.success_reward and info["reward_lift"] == env.lift_weight
    env.close()


@pytest.mark.slow
def test_the_planner_expert_demonstration_succeeds_in_physics() -> None:
    # The first plan builds the planner's NLP structures (about a minute here); the second
    # reuses them. An object out of reach has no plan and expert_actions says so.
    env = gymnasium.make(REACH_GRASP_ID)
    env.reset(seed=0)
    demo = env.unwrapped.expert_demo()
    assert demo.usable, demo.message
    assert demo.actions.shape == demo.references.shape and demo.actions.shape[1] == 11
    assert demo.actions.dtype == np.float32 and np.abs(demo.actions).max() <= 1.0
    assert {"reach", "close", "lift", "hold"} == set(demo.labels.tolist())
    assert demo.subproblems and all(s["success"] for s in demo.subproblems)
    info: dict = {}
    for action in demo.actions:
        _, _, terminated, truncated, info = env.step(action)
        assert not info["collision"]
        if terminated or truncated:
            break
    assert info["is_success"], info

    env.reset(seed=0, options={"object_xy": (-1.0, 0.9)})  # beyond the arm's reach
    with pytest.raises(EnvError, match="no demonstration"):
        env.unwrapped.expert_actions()
    env.close()


def test_reset_noise_perturbs_the_start_posture_reproducibly() -> None:
    env = ReachGraspEnv(reset_noise_scale=0.05)
    a, _ = env.reset(seed=3)
    b, _ = env.reset(seed=4)
    c, _ = env.reset(seed=3)
    np.testing.assert_array_equal(a, c)
    assert 0.0 < np.abs(a[:7] - env._home_arm).max() <= 0.05 + 1e-6
    assert not np.array_equal(a[:7], b[:7])
    np.testing.assert_allclose(a[22:29], a[0:7], atol=1e-6)  # targets start at the posture
    env.close()
