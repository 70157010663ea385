"""CasADi forward kinematics equals mj_kinematics (1e-9) on the ARoS arms and other arms."""

import mujoco
import numpy as np
import pytest
from test_planner_models import SCENE, aros_like_model, irregular_arm_model

from aros_sim.robot import arm_description
from planners.errors import InvalidInputError, UnknownNameError
from planners.kinematics import TreeKinematics

FINGER_JOINTS = ["f1_spread", "f2_spread", "f1_prox", "f1_dist", "f2_prox", "f2_dist",
                 "f3_prox", "f3_dist"]
SITES = ["shoulder", "elbow", "wrist", "palm", "f1_tip", "f2_tip", "f3_tip"]


def _models():
    out = [("aros_like", aros_like_model())]
    if SCENE.exists():
        out.append(("scene", mujoco.MjModel.from_xml_path(str(SCENE))))
    return out


def _check(model, joints, sites, seed, n=20, qpos=None):
    """FK of ``sites`` equals MuJoCo's at ``n`` random values of ``joints``, the others at
    ``qpos`` (given to the kinematics too) or else at qpos0; returns the last MjData."""
    kin = TreeKinematics(model, joints, qpos)
    fk = kin.function([kin.site_frame(s) for s in sites])
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    ids = [model.joint(j).qposadr[0] for j in joints]
    for _ in range(n):
        q = rng.uniform(-3, 3, len(joints))
        data.qpos[:] = model.qpos0 if qpos is None else qpos
        data.qpos[ids] = q
        mujoco.mj_kinematics(model, data)
        pos, rot = (np.array(v) for v in fk(q))
        for k, s in enumerate(sites):
            # 1e-9: both are double-precision products of the same rotations.
            np.testing.assert_allclose(pos[:, k], data.site(s).xpos, atol=1e-9)
            np.testing.assert_allclose(rot[:, 3 * k:3 * k + 3],
                                       data.site(s).xmat.reshape(3, 3), atol=1e-9)
    return data, q


@pytest.mark.parametrize("name,model", _models())
@pytest.mark.parametrize("side", ["right", "left"])
def test_aros_arm_and_hand_match_mujoco(name, model, side):
    joints = [f"{side}_j{k}" for k in range(1, 8)] + [f"{side}_{j}" for j in FINGER_JOINTS]
    _check(model, joints, [f"{side}_{s}" for s in SITES], seed=1)


def test_irregular_arm_matches_mujoco():
    _check(irregular_arm_model(), ["a1", "a2", "a3", "s4", "a5", "a6"], ["tool", "branch_tip"],
           seed=2)


BALL_ARM = """
<mujoco>
  <worldbody>
    <body name="base" pos="0 0 0.5">
      <joint name="h1" axis="0 0 1"/>
      <geom type="capsule" size="0.03" fromto="0 0 0 0 0 0.2"/>
      <body name="upper" pos="0 0 0.2">
        <joint name="ball" type="ball" pos="0 0 0.02"/>
        <geom type="capsule" size="0.03" fromto="0 0 0 0.2 0 0"/>
        <body name="slider" pos="0.2 0 0">
          <joint name="slide" type="slide" axis="1 0 0"/>
          <joint name="h2" axis="0 1 0" pos="0.01 0 0"/>
          <geom type="capsule" size="0.02" fromto="0 0 0 0 0 -0.15"/>
          <body name="tip" pos="0 0 -0.15">
            <joint name="passive" axis="1 0 0" ref="0.3"/>
            <geom type="sphere" size="0.01"/>
            <site name="tool" pos="0 0.02 -0.05"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.mark.parametrize("xml, joints, sites", [
    (BALL_ARM, ["h1", "h2"], ["tool"]),
    (None, [f"right_j{k}" for k in range(1, 8)], [f"right_{s}" for s in SITES]),
])
def test_undriven_joints_held_at_a_given_posture_match_mujoco(xml, joints, sites):
    # Joints of the tree the planner does not drive (a ball, a slide, a hinge with a ref;
    # ARoS's hand when only its arm is driven) sit where a given qpos puts them, as in
    # MuJoCo; without one at qpos0.
    model = mujoco.MjModel.from_xml_string(xml) if xml else aros_like_model()
    rng = np.random.default_rng(4)
    for _ in range(5):
        qpos = model.qpos0 + rng.uniform(-1, 1, model.nq)
        for j in range(model.njnt):  # ball joints: a unit quaternion
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
                a = model.jnt_qposadr[j]
                qpos[a:a + 4] /= np.linalg.norm(qpos[a:a + 4])
        data, q = _check(model, joints, sites, seed=5, n=3, qpos=qpos)
        kin = TreeKinematics(model, joints)  # the same joints at qpos0 instead
        at_qpos0 = kin.function([kin.site_frame(sites[-1])])
        assert np.abs(np.array(at_qpos0(q)[0]).ravel() - data.site(sites[-1]).xpos).max() > 1e-3
    with pytest.raises(InvalidInputError, match="qpos"):
        TreeKinematics(model, joints, np.zeros(model.nq + 1))


def test_unknown_joint_lists_available():
    with pytest.raises(UnknownNameError, match="a1"):
        TreeKinematics(irregular_arm_model(), ["a1", "nope"])


def test_site_off_tree_rejected():
    kin = TreeKinematics(aros_like_model(), [f"right_j{k}" for k in range(1, 8)])
    with pytest.raises(InvalidInputError):
        kin.site_frame("left_palm")


@pytest.mark.parametrize("name,model", _models())
def test_ik_seed_task_and_jacobian_match_mujoco(name, model):
    """The IK seed's palm point, axes and their Jacobian (CasADi) equal MuJoCo's site pose
    and mj_jacSite for random arm postures (the aros-like arm's Jacobian has structural
    zeros: the seed must read it densely)."""
    from planners.arm_model import ArmModel
    from planners.ik_seed import IkSeed
    from planners.settings import BodyModelSettings

    desc = arm_description(model, "right")
    arm = ArmModel(model, desc, BodyModelSettings())
    fn = IkSeed(model, arm)._task_function()
    data = mujoco.MjData(model)
    site = model.site(desc.palm_site).id
    qadr = [model.joint(j).qposadr[0] for j in desc.driven_joints]
    dadr = [model.joint(j).dofadr[0] for j in desc.arm_joints]
    rng = np.random.default_rng(3)
    point, u1, u2 = np.array([0.01, -0.02, 0.09]), np.array([0.0, 0, 1]), np.array([1.0, 0, 0])
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for _ in range(10):
        x = np.concatenate([rng.uniform(-2, 2, 7), [0.0, 0.6]])
        data.qpos[:] = model.qpos0
        data.qpos[qadr] = arm.model_q_numeric(x)[0]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jp, jr, site)
        rot = data.site_xmat[site].reshape(3, 3)
        want = np.concatenate([data.site_xpos[site] + rot @ point, rot @ u1, rot @ u2])
        jr_a = jr[:, dadr]

        def cross(v):
            return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])

        jac = np.vstack([jp[:, dadr] - cross(rot @ point) @ jr_a, -cross(rot @ u1) @ jr_a,
                         -cross(rot @ u2) @ jr_a])
        out, _ = fn(q=x[:7], hand=x[7:], point=point, u1=u1, u2=u2)
        np.testing.assert_allclose(out["task"], want, atol=1e-9)
        np.testing.assert_allclose(out["jac"].reshape(7, 9).T, jac, atol=1e-9)


@pytest.mark.parametrize("name,model", _models())
@pytest.mark.parametrize("with_x_axis", [False, True])
def test_ik_seed_step_is_the_damped_least_squares_step(name, model, with_x_axis):
    """The seed's one-call step (normal-equation form, rows of weight 0 for a missing x
    axis) equals the textbook row form ``J^T (J J^T + d^2 I)^-1 e`` on the task function's
    rows (checked against MuJoCo above), with the step length capped and the joint limits
    clipped."""
    from planners.arm_model import ArmModel
    from planners.ik_seed import IkSeed
    from planners.settings import BodyModelSettings

    desc = arm_description(model, "right")
    arm = ArmModel(model, desc, BodyModelSettings())
    seed = IkSeed(model, arm)
    task_fn, step_fn = seed._task_function(), seed._step_function()
    rng = np.random.default_rng(5)
    point, u1, u2 = np.array([0.0, 0.0, 0.05]), np.array([0.0, 0, 1]), np.array([1.0, 0, 0])
    rows = slice(0, 9) if with_x_axis else slice(0, 6)
    w = np.array([1.0] * 3 + [0.3] * 6)
    capped = 0
    for _ in range(12):
        q, hand = rng.uniform(seed.lower, seed.upper), np.array([0.0, 0.6])
        want = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.normal(size=3),
                               rng.normal(size=3) if with_x_axis else np.zeros(3)])
        damping, step = 0.05, float(rng.choice([0.3, 10.0]))
        out, _ = task_fn(q=q, hand=hand, point=point, u1=u1, u2=u2)
        jac = out["jac"].reshape(7, 9).T
        err = ((want - out["task"]) * w)[rows]
        jw = (jac * w[:, None])[rows]
        dq = jw.T @ np.linalg.solve(jw @ jw.T + damping**2 * np.eye(jw.shape[0]), err)
        if np.linalg.norm(dq) > step:
            dq *= step / np.linalg.norm(dq)
            capped += 1
        expect = np.clip(q + dq, seed.lower, seed.upper)
        got, _ = step_fn(q=q, hand=hand, point=point, u1=u1, u2=u2, want=want,
                         w=np.where(np.arange(9) < rows.stop, w, 0.0), damping=damping,
                         step=step)
        np.testing.assert_allclose(got["err"][0], np.linalg.norm(err), rtol=1e-12)
        np.testing.assert_allclose(got["q_next"], expect, atol=1e-10)
    assert 0 < capped < 12  # both branches of the step cap were exercised
