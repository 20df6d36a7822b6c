"""One source, two engines: MuJoCo and Pinocchio must agree on the dynamics of every model."""

import numpy as np
import pinocchio as pin
import pytest

from bipedsim.errors import ModelError
from bipedsim.model.check import engine_discrepancy, random_state
from bipedsim.model.robot import LEGS, Robot, load_robot
from conftest import FIXTURES

RTOL = 1e-9  # relative to the largest entry of the compared quantity

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def test_mujoco_and_pinocchio_agree(any_robot: Robot):
    """Mass matrix, bias and gravity forces, centre of mass, contact point positions and Jacobians at
    50 random states (bipedsim.model.check)."""
    discrepancy = engine_discrepancy(any_robot)
    assert set(discrepancy) == {"mass matrix", "bias forces", "gravity", "centre of mass", "contact point positions",
                                "contact point Jacobians"}
    worst = max(discrepancy, key=discrepancy.get)
    assert discrepancy[worst] < RTOL, f"{worst}: relative error {discrepancy[worst]:.2e}"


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


def test_turning_the_robot_rigidly_keeps_its_motion(any_robot: Robot):
    """`Robot.rotated` by 3 deg about the lateral axis (a ground's tilt), from a random state: every frame
    lands where the rotation takes it (the feet turned with it), the kinetic energy is unchanged, the
    centre of mass and the momentum turn, a free flyer's body-frame velocity is kept, and turning back
    gives the state again. Gregg's divider yaws about the world vertical only: it cannot be turned."""
    robot, model = any_robot, any_robot.model
    q, v = random_state(robot, np.random.default_rng(7))
    R = pin.rpy.rpyToMatrix(0.0, np.radians(3.0), 0.0)
    if robot.name == "compass3d_divider":
        with pytest.raises(ModelError, match="the robot's joints cannot turn it rigidly by this rotation"):
            robot.rotated(q, v, R)
        return
    q_turned, v_turned = robot.rotated(q, v, R)
    before, after = model.createData(), model.createData()
    for data, state in ((before, (q, v)), (after, (q_turned, v_turned))):
        pin.framesForwardKinematics(model, data, state[0])
        pin.computeCentroidalMomentum(model, data, *state)
    for f, frame in enumerate(model.frames):
        if frame.parentJoint > 0:
            np.testing.assert_allclose(after.oMf[f].translation, R @ before.oMf[f].translation, atol=1e-10)
    for leg in LEGS:
        for point in robot.legs[leg].contacts:
            np.testing.assert_allclose(after.oMf[point.frame_id].rotation, R @ before.oMf[point.frame_id].rotation,
                                       atol=1e-10)
    assert pin.computeKineticEnergy(model, after, q_turned, v_turned) == pytest.approx(
        pin.computeKineticEnergy(model, before, q, v), rel=1e-10)
    np.testing.assert_allclose(after.com[0], R @ before.com[0], atol=1e-10)
    np.testing.assert_allclose(after.hg.linear, R @ before.hg.linear, atol=1e-9)
    np.testing.assert_allclose(after.hg.angular, R @ before.hg.angular, atol=1e-9)
    for _, _, _, iv in robot.free_joints:
        np.testing.assert_allclose(v_turned[iv:iv + 6], v[iv:iv + 6], atol=1e-9)
    q_back, v_back = robot.rotated(q_turned, v_turned, R.T)
    # 1e-8: the fixture's neck, a ball joint, spins by 2e-9 rad about the line through its body's points,
    # which no point shows (the solver's steps there and back do not quite cancel); the rest to 3e-15.
    np.testing.assert_allclose(pin.difference(model, q, q_back), 0.0, atol=1e-8)
    np.testing.assert_allclose(v_back, v, atol=1e-8)
    assert robot.rotated(q, v, np.eye(3))[0] is not q  # the identity: copies, unchanged
    np.testing.assert_array_equal(robot.rotated(q, v, np.eye(3))[1], v)


def test_model_description_errors_name_file_and_key(tmp_path):
    (tmp_path / "robot.toml").write_text('description = "x"\nmjcf = "missing.xml"\n')
    with pytest.raises(ModelError, match=r"robot.toml: key 'leg_length_m': missing; expected a finite number"):
        Robot(tmp_path)


def compass_description(tmp_path, old: str, new: str):
    """models/compass/robot.toml in tmp_path (its files by absolute path) with `old` replaced by `new`."""
    compass = load_robot("compass").directory
    text = (compass / "robot.toml").read_text()
    for key, name in (("mjcf", "compass.xml"), ("scene", "scene.xml")):
        text = text.replace(f'{key} = "{name}"', f'{key} = "{compass / name}"')
    assert old in text
    (tmp_path / "robot.toml").write_text(text.replace(old, new))
    return tmp_path


@pytest.mark.parametrize("old, new, message", [
    ("[mirror]", '[roles]\nheading = "base.yaw"\n\n[mirror]',
     "key 'roles.heading': 'base.yaw' needs a floating base (a free root joint); compass.xml has none"),
    ("[mirror]", '[roles]\nwaist = "theta_left"\n\n[mirror]',
     "key 'roles.waist': unknown role; expected one of heading, torso_roll, torso_pitch"),
    ('coordinates = ["theta_left", "theta_right"]', 'coordinates = ["theta_left", "thigh"]',
     "key 'section.coordinates': compass.xml has no joint 'thigh'"),
    ('guard = { kind = "foot_height", leg = "right" }', 'guard = { kind = "foot_height", leg = "right", point = "toe" }',
     "key 'domains[0].guard.point': the right leg has no contact point 'toe'; its contact points: foot"),
    ("[mirror]", '[urdf]\npackage = "example-robot-data"\nrobot = "bolt"\n\n[mirror]',
     "expected exactly one robot source: key 'mjcf' (with 'scene') or table 'urdf' (package and robot)"),
    ('sensor = "foot_left_contact"', 'sensor = "hip_site"', "key 'legs.left.contacts[0].sensor': compass.xml has no sensor 'hip_site'"),
])
def test_robot_description_errors_name_file_key_and_expectation(tmp_path, old, new, message):
    path = compass_description(tmp_path, old, new)
    with pytest.raises(ModelError) as error:
        Robot(path)
    assert str(error.value).endswith(message) and str(path / "robot.toml") in str(error.value)


def test_an_unknown_urdf_robot_lists_the_packages_robots(tmp_path):
    text = (FIXTURES / "bolt_height" / "robot.toml").read_text().replace('robot = "bolt"', 'robot = "bolts"')
    (tmp_path / "robot.toml").write_text(text)
    with pytest.raises(ModelError, match=r"robot.toml: key 'urdf.robot': example-robot-data has no robot 'bolts'; "
                                         r"its robots: .*\bbolt\b"):
        Robot(tmp_path)


@pytest.fixture(scope="module")
def bolt() -> Robot:
    return load_robot("bolt")


def test_bolt_loads_from_its_installed_package(bolt):
    """ODRI Bolt: Pinocchio from the package's URDF with a free flyer, MuJoCo from the same URDF completed
    by code (free joint, contact spheres, sensors, motors); nothing of it in the repository."""
    assert bolt.source.kind == "urdf" and "example-robot-data" in str(bolt.source.path)
    assert not any(bolt.directory.glob("*.urdf")) and not any(bolt.directory.glob("*.xml"))
    assert (bolt.nq, bolt.nv, bolt.nu) == (13, 12, 6) and bolt.mass == pytest.approx(1.2539, abs=1e-4)
    assert [c.site for leg in LEGS for c in bolt.legs[leg].contacts] == ["FL_FOOT", "FR_FOOT"]


@pytest.mark.parametrize("name", ["base.roll", "base.pitch", "base.yaw", "base.height"])
def test_floating_base_coordinates_have_their_time_derivatives_as_rates(bolt, name):
    """rate = d(value)/dt and J a + drift = d(rate)/dt along q(t) = q + v t + a t^2 / 2 (central differences)."""
    c = bolt.coordinate(name)
    rng = np.random.default_rng(4)
    q, v = random_state(bolt, rng)
    a = rng.normal(size=bolt.nv)
    at = lambda t: (pin.integrate(bolt.model, q, v * t + a * t * t / 2), v + a * t)
    h = 1e-6
    assert c.rate(q, v) == pytest.approx((c.value(at(h)[0]) - c.value(at(-h)[0])) / (2 * h), abs=1e-7)
    assert c.jacobian(q) @ a + c.drift(q, v) == pytest.approx((c.rate(*at(h)) - c.rate(*at(-h))) / (2 * h), abs=1e-6)


def test_a_section_with_the_base_height_solves_the_stance_knee():
    """base.height on the section: the stance foot reaches the ground by the joints of section.solve."""
    robot = Robot(FIXTURES / "bolt_height")
    x = np.array([0.36, 0.05, -0.1, 0.02, 0.3, -0.02, -0.2, 0.4, 0.1, -0.2, 0.3, 0.0, 0.5, 0.2, -0.4, 0.6])
    q, v = robot.state_from_section(x)
    np.testing.assert_allclose(robot.section_coordinates(q, v), x, atol=1e-12)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, v)
    pin.updateFramePlacements(robot.model, data)
    frame = robot.legs["left"].frame_id
    np.testing.assert_allclose(data.oMf[frame].translation, 0.0, atol=1e-12)
    np.testing.assert_allclose(pin.getFrameVelocity(robot.model, data, frame, LWA).linear, 0.0, atol=1e-12)
    knee = robot.joint_index("FL_KFE")[0]
    assert abs(q[knee]) > 0.1  # it bent to reach the ground from 0.36 m
