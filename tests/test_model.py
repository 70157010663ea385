"""The ARoS model: compilation, the DH kinematics, names, limits, and physical sanity."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from aros_sim import model as aros_model
from aros_sim import names

DEG = math.pi / 180.0

# The reference's modified DH table, written here independently of the model generator.
ALPHA = np.radians([90, 90, -90, 90, -90, 90, -90])
D = np.array([0.340, 0.0, 0.390, 0.0, 0.374, 0.0, 0.280])
BASE = {
    "right": (np.array([0.0, 0.05, 1.5]), np.diag([-1.0, -1.0, 1.0])),
    "left": (np.array([0.0, -0.05, 1.5]), np.diag([-1.0, 1.0, -1.0])),
}
LIMITS = {
    "right": [(-150, 90), (-95, 45), (-90, 140), (-165, 10), (-165, 165), (-120, 120), (-90, 165)],
    "left": [(-90, 150), (-95, 45), (-140, 90), (-165, 10), (-165, 165), (-120, 120), (90, 330)],
}
PARK = {
    "right": [-137.5, -77.94, 106.59, -95.42, -43.28, -64, 47.97],
    "left": [137.5, -77.94, -106.59, -95.42, 43.28, -64, 132.03],
}


def dh_frames(side: str, theta: np.ndarray) -> list[np.ndarray]:
    """World transforms of DH frames 1..7: T(i-1,i) = RotX(a) TransX(0) RotZ(theta) TransZ(d)."""
    pos, rot = BASE[side]
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rot, pos
    frames = []
    for alpha, d, th in zip(ALPHA, D, theta, strict=True):
        ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(th), math.sin(th)
        rx = np.array([[1, 0, 0, 0], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1]])
        rz = np.array([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        tz = np.eye(4)
        tz[2, 3] = d
        T = T @ rx @ rz @ tz
        frames.append(T.copy())
    return frames


def all_xml_files() -> list[Path]:
    root = aros_model.assets_dir()
    return [root / "aros.xml", root / "scene.xml", *sorted((root / "objects").glob("*.xml"))]


@pytest.mark.parametrize("path", all_xml_files(), ids=lambda p: p.name)
def test_every_xml_compiles_and_steps_under_random_controls(path: Path) -> None:
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    steps = int(round(2.0 / model.opt.timestep))
    for i in range(steps):
        if i % 50 == 0 and model.nu:  # a new random command every 0.1 s, within ctrlrange
            data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    warnings = {mujoco.mjtWarning(i).name: w.number for i, w in enumerate(data.warning) if w.number}
    assert warnings == {}


@pytest.mark.parametrize("side", names.SIDES)
def test_sites_match_dh_forward_kinematics(robot_model: mujoco.MjModel, side: str) -> None:
    data = mujoco.MjData(robot_model)
    idx = aros_model.ArmIndex.build(robot_model, side)
    rng = np.random.default_rng(1 if side == "right" else 2)
    site_frames = dict(zip(names.arm_sites(side), (0, 2, 4, 6), strict=True))
    for _ in range(50):
        theta = rng.uniform(idx.lower, idx.upper)
        data.qpos[idx.qpos] = theta
        mujoco.mj_kinematics(robot_model, data)
        frames = dh_frames(side, theta)
        for site, k in site_frames.items():
            np.testing.assert_allclose(data.site(site).xpos, frames[k][:3, 3], atol=1e-9)
        # The palm site's frame is DH frame 7 (z = approach direction).
        np.testing.assert_allclose(
            data.site(f"{side}_palm").xmat.reshape(3, 3), frames[6][:3, :3], atol=1e-9
        )


def test_park_posture_matches_reference_check_values(robot_model: mujoco.MjModel) -> None:
    data = mujoco.MjData(robot_model)
    aros_model.reset_home(robot_model, data)
    expected = {
        "right_shoulder": (0, 0.39, 1.5),
        "right_elbow": (0.2812, 0.4715, 1.2423),
        "right_wrist": (-0.0017, 0.5681, 1.0176),
        "right_palm": (-0.2219, 0.3951, 1.0162),
    }
    for site, pos in expected.items():  # the reference gives 4 decimals
        np.testing.assert_allclose(data.site(site).xpos, pos, atol=6e-5)


def test_names_counts_limits_and_home(scene_model: mujoco.MjModel) -> None:
    m = scene_model
    assert m.nu == 22
    assert m.body("aros").id > 0
    for side in names.SIDES:
        for joint, (lo, hi) in zip(names.arm_joints(side), LIMITS[side], strict=True):
            np.testing.assert_allclose(m.joint(joint).range, np.radians([lo, hi]), atol=1e-12)
        for s in (*names.arm_sites(side), *names.fingertip_sites(side)):
            assert m.site(s).id >= 0
        assert m.body(names.hand_body(side)).id > 0
    expected_actuators = [a for side in names.SIDES for a in names.actuators(side)]
    assert [m.actuator(i).name for i in range(m.nu)] == expected_actuators
    assert all(m.actuator(a).trntype == mujoco.mjtTrn.mjTRN_JOINT for a in expected_actuators)
    # Arm actuators are torque motors with the chosen limits; hands are position servos.
    assert m.actuator("right_j1").gainprm[0] == 1.0 and m.actuator("right_j1").biastype == 0
    assert m.actuator("right_f1").biastype == mujoco.mjtBias.mjBIAS_AFFINE
    for cam in names.CAMERAS:
        assert m.camera(cam).id >= 0
    for slot in names.SLOTS:
        assert m.site(slot).id >= 0
    for body in names.OBJECT_BODIES:
        assert m.body(body).jntnum == 1 and m.jnt_type[m.body(body).jntadr] == 0  # free
    assert m.body(names.HUMAN_HAND).mocapid >= 0
    key = m.key("home")
    for side in names.SIDES:
        idx = aros_model.ArmIndex.build(m, side)
        np.testing.assert_allclose(key.qpos[idx.qpos], np.radians(PARK[side]), atol=1e-12)
        prox = key.qpos[idx.hand_qpos[[2, 4, 6]]]
        np.testing.assert_allclose(prox, np.radians(70.0), atol=1e-12)
        np.testing.assert_allclose(key.qpos[idx.hand_qpos[[3, 5, 7]]], prox / 3 + 0.87, atol=1e-9)


def test_visual_geoms_never_collide_and_collision_geoms_are_primitives(
    robot_model: mujoco.MjModel,
) -> None:
    m = robot_model
    for g in range(m.ngeom):
        if m.geom_group[g] == 2:
            assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0
        if m.geom_contype[g] or m.geom_conaffinity[g]:
            assert m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH


def test_home_has_no_contacts_on_the_robot(scene_model: mujoco.MjModel) -> None:
    data = mujoco.MjData(scene_model)
    aros_model.reset_home(scene_model, data)
    robot = set(aros_model.robot_body_ids(scene_model).tolist())
    touching = [
        (scene_model.geom(c.geom1).name, scene_model.geom(c.geom2).name)
        for c in data.contact[: data.ncon]
        if scene_model.geom_bodyid[c.geom1] in robot or scene_model.geom_bodyid[c.geom2] in robot
    ]
    assert touching == []


def _hold_with_gravity_compensation(model, data, seconds: float) -> tuple[float, dict]:
    arms = [aros_model.ArmIndex.build(model, s) for s in names.SIDES]
    q0 = data.qpos.copy()
    drift = 0.0
    for _ in range(int(round(seconds / model.opt.timestep))):
        for a in arms:
            data.ctrl[a.arm_act] = data.qfrc_bias[a.dof]
        mujoco.mj_step(model, data)
        for a in arms:
            drift = max(drift, float(np.abs(data.qpos[a.qpos] - q0[a.qpos]).max()))
    return drift, {}


def test_home_holds_still_with_gravity_compensation(scene_model: mujoco.MjModel) -> None:
    data = mujoco.MjData(scene_model)
    aros_model.reset_home(scene_model, data)
    drift, _ = _hold_with_gravity_compensation(scene_model, data, 2.0)
    assert math.degrees(drift) < 0.1


def test_without_compensation_the_arm_sags(scene_model: mujoco.MjModel) -> None:
    """The hold test can fail: with zero torque the arms fall."""
    data = mujoco.MjData(scene_model)
    aros_model.reset_home(scene_model, data)
    q0 = data.qpos.copy()
    for _ in range(250):
        mujoco.mj_step(scene_model, data)
    idx = aros_model.ArmIndex.build(scene_model, "right")
    assert math.degrees(np.abs(data.qpos[idx.qpos] - q0[idx.qpos]).max()) > 1.0


def test_objects_rest_on_the_table(scene_model: mujoco.MjModel) -> None:
    data = mujoco.MjData(scene_model)
    aros_model.reset_home(scene_model, data)
    ids = [scene_model.body(b).id for b in names.OBJECT_BODIES]
    start = data.xpos[ids].copy()
    worst = 0.0
    for _ in range(1000):
        mujoco.mj_step(scene_model, data)
        worst = max(worst, float(np.linalg.norm(data.xpos[ids] - start, axis=1).max()))
    assert worst < 1e-3


def test_finger_coupling_and_spread_symmetry(robot_model: mujoco.MjModel) -> None:
    m = robot_model
    data = mujoco.MjData(m)
    aros_model.reset_home(m, data)
    idx = aros_model.ArmIndex.build(m, "right")
    data.ctrl[idx.hand_act] = [0.6, 1.1, 1.1, 0.4]  # spread, f1, f2, f3
    for _ in range(1000):
        data.ctrl[idx.arm_act] = data.qfrc_bias[idx.dof]
        mujoco.mj_step(m, data)
    h = data.qpos[idx.hand_qpos]
    np.testing.assert_allclose(h[0], h[1], atol=2e-3)  # spread joints equal
    np.testing.assert_allclose(h[0], 0.6, atol=2e-2)
    np.testing.assert_allclose(h[[2, 4, 6]], [1.1, 1.1, 0.4], atol=2e-2)
    np.testing.assert_allclose(h[[3, 5, 7]], h[[2, 4, 6]] / 3 + 0.87, atol=2e-3)
    # Fingers 1 and 2 spread in opposite directions, mirror images about the palm's y-z plane.
    palm = data.site("right_palm")
    rel = [palm.xmat.reshape(3, 3).T @ (data.site(f"right_f{k}_tip").xpos - palm.xpos)
           for k in (1, 2)]
    np.testing.assert_allclose(rel[0] * [-1, 1, 1], rel[1], atol=2e-3)


def test_assets_are_found_through_the_package() -> None:
    root = aros_model.assets_dir()
    assert (root / "aros.xml").is_file() and (root / "scene.xml").is_file()
    assert {p.stem for p in (root / "objects").glob("*.xml")} >= {"wheel", "nut", "column"}


def test_robot_cannot_reach_the_floor_it_does_not_collide_with(
    scene_model: mujoco.MjModel,
) -> None:
    """The robot's geoms skip the floor (contact bits, to spare the collision pass); that is
    safe only while no posture brings one down to it. Bound: every point of a moving geom
    lies within the summed body offsets, geom offset and bounding radius of its arm's first
    moving body, whose origin the first joint's axis passes through."""
    m = scene_model
    data = mujoco.MjData(m)
    aros_model.reset_home(m, data)
    floor = m.geom("floor").id
    robot = set(aros_model.robot_body_ids(m).tolist())

    def collide(g1: int, g2: int) -> bool:
        return bool(m.geom_contype[g1] & m.geom_conaffinity[g2]
                    or m.geom_contype[g2] & m.geom_conaffinity[g1])

    colliding = [g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]]
    assert not any(collide(floor, g) for g in colliding if m.geom_bodyid[g] in robot)
    wheel = m.geom_bodyid == m.body("wheel1").id
    assert all(collide(floor, g) for g in np.flatnonzero(wheel))  # dropped objects still land
    assert np.all(m.jnt_pos[[j for j in range(m.njnt) if m.jnt_bodyid[j] in robot]] == 0)
    lowest = np.inf
    for g in colliding:
        b = int(m.geom_bodyid[g])
        if b not in robot or m.body_weldid[b] == 0:
            continue  # torso, pedestal and head stand still
        reach = np.linalg.norm(m.geom_pos[g]) + m.geom_rbound[g]
        while m.body_weldid[m.body_parentid[b]] != 0:  # up to the arm's first moving body
            reach += np.linalg.norm(m.body_pos[b])
            b = int(m.body_parentid[b])
        lowest = min(lowest, data.xpos[b][2] - reach)
    assert lowest > 0.1, f"a robot geom can come within {lowest:.3f} m of the floor"
