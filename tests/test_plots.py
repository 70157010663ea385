"""Plots of a run: data extraction from a model, obstacle outlines, and the PNGs written."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from aros_sim import plots
from aros_sim.errors import RenderError

sys.path.insert(0, str(Path(__file__).parent))
from render_scene import SCENE_XML  # noqa: E402

ARM = {"arm": ["shoulder", "elbow"]}


@pytest.fixture(scope="module")
def model():
    import mujoco

    return mujoco.MjModel.from_xml_string(SCENE_XML)


def _run(model, n: int = 401):
    """A reach (0-1 s, minimum jerk, with a bounce in the elbow) and a return (1-2 s)."""
    import mujoco

    time = np.linspace(0.0, 2.0, n)
    s = np.clip(time, 0.0, 1.0)
    r = np.clip(time - 1.0, 0.0, 1.0)
    minjerk = lambda x: 10 * x**3 - 15 * x**4 + 6 * x**5  # noqa: E731
    qpos = np.tile(model.qpos0, (n, 1))
    qpos[:, 7] = 0.8 * minjerk(s) - 0.8 * minjerk(r)
    qpos[:, 8] = 0.6 * 64 * s**3 * (1 - s) ** 3  # bounce: out and back within the reach
    qvel = np.zeros((n, model.nv))
    qvel[:, 6:8] = np.gradient(qpos[:, 7:9], time, axis=0)
    data = mujoco.MjData(model)
    palm = []
    for q in qpos:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        palm.append(data.site("palm").xpos.copy())
    return time, qpos, qvel, np.array(palm), data


def test_arm_trajectories_pick_the_named_joints(model) -> None:
    time, qpos, qvel, _, _ = _run(model)
    q, qd = plots.arm_trajectories(model, qpos, qvel, ARM)
    np.testing.assert_array_equal(q["arm"], qpos[:, 7:9])
    np.testing.assert_array_equal(qd["arm"], qvel[:, 6:8])
    with pytest.raises(RenderError, match="'wrist' of arm 'arm'"):
        plots.arm_trajectories(model, qpos, qvel, {"arm": ["wrist"]})


def test_reference_from_ctrl_reads_position_actuators(model) -> None:
    ctrl = np.array([[0.1, 0.2], [0.3, 0.4]])
    ref = plots.reference_from_ctrl(model, ctrl, {"arm": ["elbow", "shoulder"]})
    np.testing.assert_array_equal(ref["arm"], ctrl[:, [1, 0]])


def test_reference_from_ctrl_refuses_motors() -> None:
    import mujoco

    motor = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><joint name="j"/><geom size=".1"/></body></worldbody>'
        '<actuator><motor joint="j"/></actuator></mujoco>'
    )
    with pytest.raises(RenderError, match="'j' is not driven by a position servo"):
        plots.reference_from_ctrl(motor, np.zeros((2, 1)), {"arm": ["j"]})


def test_obstacles_outline_their_geoms(model) -> None:
    import mujoco

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    table, post = plots.obstacles_from_model(model, data, ["table", "post"])
    corners = table.parts[0]
    # The table top: a 1.0 x 0.6 x 0.04 m box centred at (0, 0.4, 0.35).
    np.testing.assert_allclose(corners.min(axis=0), [-0.5, 0.1, 0.33], atol=1e-9)
    np.testing.assert_allclose(corners.max(axis=0), [0.5, 0.7, 0.37], atol=1e-9)
    # The post: a cylinder of radius 0.05 m, so its top-view hull is (nearly) a disc.
    hull = plots._hull(post.parts[0][:, :2])
    radii = np.linalg.norm(hull - [0.3, 0.5], axis=1)
    np.testing.assert_allclose(radii, 0.05, atol=1e-9)
    (by_id,) = plots.obstacles_from_model(model, data, [model.body("box").id])
    assert by_id.name == "box" and by_id.parts[0].shape == (8, 3)
    with pytest.raises(RenderError, match="neither a geom nor a body"):
        plots.obstacles_from_model(model, data, ["ghost"])
    with pytest.raises(RenderError, match="planes cannot"):
        plots.obstacles_from_model(model, data, ["floor"])


def test_hull_of_a_square_with_inner_points() -> None:
    pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.2, 0.7]], dtype=float)
    hull = plots._hull(pts)
    assert len(hull) == 4
    assert {tuple(p) for p in hull} == {(0, 0), (1, 0), (1, 1), (0, 1)}


def test_write_plots_writes_every_figure(model, tmp_path: Path) -> None:
    import matplotlib.image

    time, qpos, qvel, palm, data = _run(model)
    data.qpos[:] = qpos[0]
    import mujoco

    mujoco.mj_forward(model, data)
    obstacles = plots.obstacles_from_model(model, data, ["table", "post"])
    q_ref = {"arm": qpos[:, 7:9] + 0.01 * np.sin(time)[:, None]}
    errors = {
        "arm": q_ref["arm"] - qpos[:, 7:9],
        "max |error|": np.abs(q_ref["arm"] - qpos[:, 7:9]).max(axis=1),
    }
    segments = [(0.0, 1.0, "reach-to-grasp wheel"), (1.0, 2.0, "return")]
    paths = plots.write_plots(
        model, time, qpos, qvel, ARM, tmp_path,
        segments=segments, palm={"arm": palm}, obstacles=obstacles, tracking_error=errors,
    )  # fmt: skip
    names = [p.name for p in paths]
    assert names == [
        "joints.png",
        "joints_01_reach_to_grasp_wheel.png",
        "joints_02_return.png",
        "palm_path.png",
        "tracking_error.png",
    ]
    for path in paths:
        image = matplotlib.image.imread(path)
        assert image.ndim == 3 and image.shape[0] > 300 and image.shape[1] > 300
        assert image[..., :3].std() > 0.05  # drawn on, not blank


def test_shape_mismatches_are_reported(model, tmp_path: Path) -> None:
    time = np.linspace(0, 1, 10)
    with pytest.raises(RenderError, match="do not match"):
        plots.plot_joint_profiles(
            time, {"arm": np.zeros((9, 2))}, {"arm": np.zeros((9, 2))}, ARM, tmp_path / "j.png"
        )
    with pytest.raises(RenderError, match="does not match 10 samples"):
        plots.plot_tracking_error(time, {"arm": np.zeros((9, 2))}, tmp_path / "e.png")
    with pytest.raises(RenderError, match=r"must be \(n, 3\)"):
        plots.plot_palm_paths({"arm": np.zeros((10, 2))}, tmp_path / "p.png")
