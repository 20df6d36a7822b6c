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


def test_the_stance_leg_angle_is_the_hip_ahead_of_the_foot(five_link):
    """Straight legs tilted forward by the stance hip's pitch: the angle is minus that pitch (a positive
    hip pitch swings the foot back, the hip ahead of it), eq. 71's theta."""
    robot = five_link
    x = np.zeros(16)
    x[robot.section_names.index("pitch_stance")] = 0.2
    q, v = robot.state_from_section(x)
    k = Kinematics(robot)
    k.update(q, v)
    assert FUNCTIONS["stance_leg_angle"](robot)(k)[0] == pytest.approx(0.2, abs=1e-12)


def test_the_stance_leg_roll_is_the_hips_lateral_lean(five_link):
    """Straight legs, the torso upright, the stance hip rolled by 0.1 rad: the hip leans 0.1 rad to the
    right of the foot (a positive roll swings the leg out to the left), so the angle is -0.1."""
    robot = five_link
    x = np.zeros(16)
    x[robot.section_names.index("roll_stance")] = 0.1
    q, v = robot.state_from_section(x)
    k = Kinematics(robot)
    k.update(q, v)
    assert FUNCTIONS["stance_leg_roll"](robot)(k)[0] == pytest.approx(-0.1, abs=1e-12)


def test_an_unknown_output_names_the_joints_and_functions(five_link):
    with pytest.raises(InputError, match="no joint 'hip' and there is no kinematic function.*swing_foot_com_frontal"):
        kinematic_function(five_link, "hip", "controller.params.outputs")
