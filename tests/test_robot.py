"""One MJCF, two engines: MuJoCo and Pinocchio must agree on the dynamics of every model."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from bipedsim.errors import ModelError
from bipedsim.robot import LEGS, Robot

N_STATES = 50
RTOL = 1e-9  # relative to the largest entry of the compared quantity

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def random_state(robot: Robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random Pinocchio state: joint angles in [-1, 1] rad, a random root pose, random velocities."""
    q = pin.neutral(robot.model)
    q[robot._vector_q] = rng.uniform(-1.0, 1.0, len(robot._vector_q))
    for _, _, iq, _ in robot._free_joints:
        q[iq:iq + 3] = rng.uniform(-1.0, 1.0, 3)
        q[iq + 3:iq + 7] = pin.Quaternion(*rng.normal(size=4)).normalized().coeffs()
    for iq, _ in robot._ball_joints:
        q[iq:iq + 4] = pin.Quaternion(*rng.normal(size=4)).normalized().coeffs()
    return q, rng.normal(size=robot.nv)


def velocity_map_rate(robot: Robot, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """dT/dt v for qvel = T(q) v: on a free joint, d/dt (R v_B) - R dv_B/dt = R (omega_B x v_B)."""
    rate = np.zeros(robot.nv)
    for _, da, iq, iv in robot._free_joints:
        R = pin.Quaternion(q[iq + 3:iq + 7]).toRotationMatrix()
        rate[da:da + 3] = R @ np.cross(v[iv + 3:iv + 6], v[iv:iv + 3])
    return rate


def assert_close(actual: np.ndarray, expected: np.ndarray, what: str) -> None:
    scale = max(np.abs(expected).max(), 1e-12)
    error = np.abs(actual - expected).max() / scale
    assert error < RTOL, f"{what}: relative error {error:.2e} (scale {scale:.3g})"


def test_mujoco_and_pinocchio_agree(any_robot: Robot):
    robot = any_robot
    m, d = robot.mj_model, mujoco.MjData(robot.mj_model)
    data = robot.model.createData()
    indices = robot.mujoco_indices(m)
    rng = np.random.default_rng(7)
    M_mj = np.zeros((robot.nv, robot.nv))
    for _ in range(N_STATES):
        q, v = random_state(robot, rng)
        T = robot.velocity_map(q)
        d.qpos[:], d.qvel[:] = robot.qpos_from_pin(q), robot.qvel_from_pin(q, v)
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M_mj)
        M = pin.crba(robot.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert_close(M, T.T @ M_mj @ T, "mass matrix")
        # Bias forces: qfrc_bias in MuJoCo dofs becomes T' (c + M_mj dT/dt v) in Pinocchio's.
        c_mj = d.qfrc_bias.copy()
        assert_close(pin.nonLinearEffects(robot.model, data, q, v),
                     T.T @ (c_mj + M_mj @ velocity_map_rate(robot, q, v)), "bias forces")
        pin.centerOfMass(robot.model, data, q)
        assert_close(data.com[0], d.subtree_com[0], "centre of mass")
        pin.computeJointJacobians(robot.model, data, q)
        pin.updateFramePlacements(robot.model, data)
        for leg in LEGS:
            frame, site = robot.legs[leg].frame_id, indices.foot_site[leg]
            assert_close(data.oMf[frame].translation, d.site_xpos[site], f"{leg} foot position")
            jacp, jacr = np.zeros((3, robot.nv)), np.zeros((3, robot.nv))
            mujoco.mj_jacSite(m, d, jacp, jacr, site)
            J = pin.getFrameJacobian(robot.model, data, frame, LWA)
            assert_close(J, np.vstack([jacp, jacr]) @ T, f"{leg} foot Jacobian")
        # Gravity alone: zero velocity.
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        assert_close(pin.computeGeneralizedGravity(robot.model, data, q), T.T @ d.qfrc_bias, "gravity")


def test_state_conversion_round_trips(any_robot: Robot):
    robot = any_robot
    q, v = random_state(robot, np.random.default_rng(3))
    qpos, qvel = robot.qpos_from_pin(q), robot.qvel_from_pin(q, v)
    np.testing.assert_allclose(robot.q_from_mujoco(qpos), q, atol=1e-15)
    np.testing.assert_allclose(robot.v_from_mujoco(qpos, qvel), v, atol=1e-14)
    np.testing.assert_allclose(robot.velocity_map(q) @ v, qvel, atol=1e-14)


def test_free_joint_conventions():
    """MuJoCo qpos quaternion (w, x, y, z) and world-frame linear velocity against Pinocchio's
    (x, y, z, w) and body-frame linear velocity, on a known rotation (90 deg about z)."""
    from conftest import FIXTURES

    robot = Robot(FIXTURES / "free_biped")
    qpos = robot.mj_model.qpos0.copy()
    qpos[3:7] = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]
    qvel = np.zeros(robot.nv)
    qvel[0] = 1.0  # moving along world +x
    q, v = robot.q_from_mujoco(qpos), robot.v_from_mujoco(qpos, qvel)
    np.testing.assert_allclose(q[3:7], [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    np.testing.assert_allclose(v[:3], [0.0, -1.0, 0.0], atol=1e-15)  # world +x is body -y


def test_configuration_rate_matches_integration(any_robot: Robot):
    """dq/dt from configuration_rate equals the finite difference of pinocchio.integrate."""
    robot = any_robot
    q, v = random_state(robot, np.random.default_rng(5))
    h = 1e-7
    finite_difference = (pin.integrate(robot.model, q, h * v) - pin.integrate(robot.model, q, -h * v)) / (2 * h)
    np.testing.assert_allclose(robot.configuration_rate(q, v), finite_difference, atol=1e-6)


def test_mirror_is_an_involution_and_reflects_the_robot(any_robot: Robot):
    """Relabeling twice is the identity; once, it swaps the feet and reflects them in the x-z plane, or,
    when it negates no joint (legs hanging from one point: models/compass, models/compass3d_divider),
    only swaps them."""
    robot = any_robot
    q, v = random_state(robot, np.random.default_rng(11))
    mirror = robot.mirror
    np.testing.assert_array_equal(mirror.q(mirror.q(q)), q)
    np.testing.assert_array_equal(mirror.v(mirror.v(v)), v)
    u = np.arange(1.0, robot.nu + 1)
    np.testing.assert_array_equal(mirror.u(mirror.u(u)), u)
    np.testing.assert_allclose(robot.B @ mirror.u(u), mirror.v(robot.B @ u), atol=1e-15)
    data, data_mirrored = robot.model.createData(), robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    pin.framesForwardKinematics(robot.model, data_mirrored, mirror.q(q))
    reflect = np.diag([1.0, -1.0, 1.0]) if robot.description["mirror"]["negate_joints"] else np.eye(3)
    for leg, other in (("left", "right"), ("right", "left")):
        np.testing.assert_allclose(data_mirrored.oMf[robot.legs[leg].frame_id].translation,
                                   reflect @ data.oMf[robot.legs[other].frame_id].translation, atol=1e-12)


def test_compass_actuation_matrix(compass: Robot):
    """The hip motor acts on the inter-leg angle theta_right - theta_left: +u on the right leg, -u on the left."""
    left, right = compass.joint_index("theta_left")[1], compass.joint_index("theta_right")[1]
    expected = np.zeros((compass.nv, 1))
    expected[left], expected[right] = -1.0, 1.0
    np.testing.assert_array_equal(compass.B, expected)


def test_state_from_section_pins_the_stance_foot(any_robot: Robot):
    robot = any_robot
    x = np.random.default_rng(2).uniform(-0.5, 0.5, len(robot.section_names))
    p_foot = np.array([0.3, -0.2, 0.1])
    q, v = robot.state_from_section(x, "left", p_foot)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, v)
    pin.updateFramePlacements(robot.model, data)
    frame = robot.legs["left"].frame_id
    expected = p_foot if not robot.planar else p_foot * [1, 0, 1]  # a planar robot stays in y = 0
    np.testing.assert_allclose(data.oMf[frame].translation, expected, atol=1e-12)
    np.testing.assert_allclose(pin.getFrameVelocity(robot.model, data, frame, LWA).linear, 0.0, atol=1e-12)
    np.testing.assert_allclose(robot.section_coordinates(q, v), x)


def test_model_description_errors_name_file_and_key(tmp_path):
    (tmp_path / "robot.toml").write_text('description = "x"\nmjcf = "missing.xml"\n')
    with pytest.raises(ModelError, match=r"robot.toml: key 'scene': missing"):
        Robot(tmp_path)
