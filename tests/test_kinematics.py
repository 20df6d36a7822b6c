"""Kinematic functions for virtual constraints (bipedsim.dynamics.kinematics): their gradients and
drifts against finite differences along q(t) = q + v t, on the five-link biped with a turned heading."""

import numpy as np
import pinocchio as pin
import pytest

from bipedsim.dynamics.kinematics import FUNCTIONS, Kinematics, kinematic_function
from bipedsim.errors import InputError
from bipedsim.model.robot import load_robot


@pytest.fixture(scope="module")
def five_link():
    return load_robot("five_link")


@pytest.mark.parametrize("name", [*FUNCTIONS, "knee_left", "theta_p"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gradient_and_drift_match_finite_differences(five_link, name, seed):
    """df/dt = G v and d2f/dt2 = drift at zero acceleration (q moving at constant v: the robot's base
    joints are slides and hinges, so q(t) = q + v t), with the heading turned and turning."""
    robot = five_link
    rng = np.random.default_rng(seed)
    q, _ = robot.state_from_section(rng.normal(size=16) * 0.3)
    v = rng.normal(size=robot.nv) * 0.5
    q[robot.role("heading", "test").q_index] = rng.uniform(-np.pi, np.pi)
    k, f = Kinematics(robot), kinematic_function(robot, name, "test")

    def value(t: float) -> float:
        k.update(pin.integrate(robot.model, q, v * t), v)
        return f(k)[0]

    k.update(q, v)
    _, gradient, drift = f(k)
    h = 1e-4
    rate = (value(h) - value(-h)) / (2 * h)
    curvature = (value(h) - 2 * value(0.0) + value(-h)) / h**2
    assert gradient @ v == pytest.approx(rate, abs=1e-8)
    assert drift == pytest.approx(curvature, abs=1e-5)


@pytest.mark.parametrize("function, joint, angle, expected", [
    ("stance_leg_angle", "pitch_stance", 0.2, 0.2),
    ("stance_leg_roll", "roll_stance", 0.1, -0.1),
])
def test_the_stance_leg_angles_are_where_the_hip_is_from_the_foot(five_link, function, joint, angle, expected):
    """Straight legs, the torso upright, one stance hip joint turned. A positive hip pitch swings the foot
    back, the hip ahead of it: the sagittal angle (eq. 71's theta) is that pitch. A positive hip roll
    swings the leg out to the left, the hip to the right of the foot: the frontal angle is minus it."""
    robot = five_link
    x = np.zeros(16)
    x[robot.section_names.index(joint)] = angle
    q, v = robot.state_from_section(x)
    k = Kinematics(robot)
    k.update(q, v)
    assert FUNCTIONS[function](robot)(k)[0] == pytest.approx(expected, abs=1e-12)


def test_an_unknown_output_names_the_joints_and_functions(five_link):
    with pytest.raises(InputError, match="no joint 'hip' and there is no kinematic function.*swing_foot_com_frontal"):
        kinematic_function(five_link, "hip", "controller.params.outputs")
