"""The kneed biped with feet (tutorial sec. 6, models/kneed): its four-domain cycle (Fig. 11) and the
domain-aware controlled symmetry with spring-dampers and scuffing prevention (sec. 6.3), on both engines."""

import math
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from bipedsim.dynamics import Dynamics
from bipedsim.engines.hybrid import WALKING_TOLERANCE, HybridModel
from bipedsim.engines.mujoco.loop import Simulation
from bipedsim.errors import InputError
from bipedsim.model.constraints import JointLock
from bipedsim.model.robot import Robot
from bipedsim.model.terrain import Ground
from controllers import CONTROLLERS
from controllers.base import ControlInput

MODEL = Path(__file__).resolve().parent.parent / "models" / "kneed"
PAPER = tomllib.loads((MODEL / "paper.toml").read_text())  # the paper's controller and knee-lock state
SAGITTAL_CONTROL = PAPER["controller"]["params"]


@pytest.fixture(scope="module")
def kneed():
    robot = Robot(MODEL)
    controller = CONTROLLERS[PAPER["controller"]["type"]](robot, SAGITTAL_CONTROL)
    model = HybridModel(robot, Ground(0.0, 1.0), controller, section="knee_free", tolerance=WALKING_TOLERANCE)
    x = np.array([PAPER["knee_lock"]["coordinates"][n] for n in robot.section_names])
    return robot, controller, model, x


@pytest.mark.parametrize("domain", ["knee_free", "knees_locked"])
def test_the_shaped_domains_move_as_the_robot_under_rotated_gravity_with_springs_and_scuff_force(kneed, domain):
    """In domains 1-2 the closed loop's constrained acceleration is that of the robot under gravity
    rotated by gamma plus the ankle springs and the toe's repulsion (the contacts and knee locks absorb
    the rest): the motor of the locked knee takes no part."""
    robot, controller, model, x = kneed
    q, v = model.state(x)
    q, v = q + 0.01, v + 0.1  # off the section: any state of the domain's configuration space
    d = model.domains[domain]
    dynamics = Dynamics(robot)
    u = controller.torques(ControlInput(0.0, q, v, "left", 0, 0.1, d))
    closed_loop, _ = dynamics.constrained_acceleration(q, v, robot.B @ u, d.constraints)
    springs = np.zeros(robot.nu)
    springs[controller.springs.actuators] = controller.springs.torques(q, v)
    shaped = controller.shaping_force(q) + controller.scuff_force(q, d.contacts[0].frame_id) + robot.B @ springs
    expected, _ = dynamics.constrained_acceleration(q, v, shaped, d.constraints)
    np.testing.assert_allclose(closed_loop, expected, atol=1e-9)
    locked = [c.v_index for c in d.constraints if isinstance(c, JointLock)]
    assert np.all(u[np.flatnonzero(np.any(robot.B[locked], axis=0))] == 0.0)
    assert np.abs(controller.scuff_force(q, d.contacts[0].frame_id)).max() > 0.0


@pytest.mark.parametrize("domain", ["heel_rocker", "toe_off"])
def test_double_support_has_the_ankle_springs_alone(kneed, domain):
    robot, controller, model, x = kneed
    q, v = model.state(x)
    u = controller.torques(ControlInput(0.0, q, v + 0.3, "left", 0, 0.1, model.domains[domain]))
    expected = np.zeros(robot.nu)
    expected[controller.springs.actuators] = controller.springs.torques(q, v + 0.3)
    np.testing.assert_array_equal(u, expected)
    assert np.abs(expected).max() > 0.0


def test_shaping_a_double_support_domain_is_refused_as_underactuated(kneed):
    robot = kneed[0]
    with pytest.raises(InputError, match="not fully actuated in domain 'heel_rocker'"):
        CONTROLLERS["symmetry"](robot, {**SAGITTAL_CONTROL, "shaping_domains": ["heel_rocker"]})
    with pytest.raises(InputError, match="no domain 'double'"):
        CONTROLLERS["symmetry"](robot, {**SAGITTAL_CONTROL, "shaping_domains": ["double"]})


def test_from_the_published_knee_lock_state_both_engines_pass_heel_strike_toe_strike_and_toe_lift(kneed):
    """Heel strike (legs swap), stance toe strike, swing toe lift-off: the hybrid model's domains in
    Fig. 11's order, and MuJoCo's guard events in the same order within 15 ms of the hybrid model's
    times, the knees held by MuJoCo's lock equalities while their domains lock them and the released
    knee flexing. (The swing that follows ends in a fall on both engines: models/kneed/README.md.)"""
    robot, controller, model, x = kneed
    q, v, _ = model.reset(model.section, *model.state(x))
    hybrid = model.step(q, v, start=model.domains["knees_locked"], stop=model.domains["knees_locked"])
    rest = model.step(hybrid.q_next, hybrid.v_next, t0=hybrid.duration, until=model.domains["toe_off"])
    phases = hybrid.phases + rest.phases
    assert [p.domain for p in phases] == ["knees_locked", "heel_rocker", "toe_off"]
    hybrid_guards = {p.domain: p.t_end for p in phases}

    sim = Simulation(robot, Ground(0.0, 1.0), controller, 0.0004, section="knee_free")
    run = sim.run(q, v, 2, start=model.domains["knees_locked"])
    guards = [e for e in run.events if e.guard_of]
    assert [e.guard_of for e in guards[:3]] == ["knees_locked", "heel_rocker", "toe_off"]
    for event in guards[:3]:
        assert event.time == pytest.approx(hybrid_guards[event.guard_of], abs=0.015)
    knee_stance, knee_swing = (robot.section_names.index(n) for n in ("knee_stance", "knee_swing"))
    heel_strike, toe_strike, toe_lift = guards[:3]
    assert abs(heel_strike.state[knee_stance]) < 5e-3 and abs(heel_strike.state[knee_swing]) < 5e-3
    assert abs(toe_lift.state[knee_stance]) < 5e-3  # the new stance knee stays locked
    expected_flexion = robot.section_coordinates(rest.q_next, rest.v_next)[knee_swing]
    # measured: 0.49 rad in MuJoCo, 0.42 on the hybrid engine
    assert toe_lift.state[knee_swing] == pytest.approx(expected_flexion, abs=0.1) and expected_flexion > 0.2


def test_the_scuffing_prevention_pushes_the_swing_toe_up_with_a_force_decaying_with_its_height(kneed):
    """K^mu (sec. 6.3): the generalized force of mu_1 exp(-mu_2 p_z) N up at the swing toe, p_z its height
    above the stance foot's ground, from kinematics computed here afresh."""
    robot, controller, model, x = kneed
    q, _ = model.state(x)
    q[robot.joint_index("knee_right")[0]] = 0.6  # the swing toe low behind the stance foot
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    toe, heel = robot.contact_point("right", "toe").frame_id, robot.contact_point("left", "heel").frame_id
    height = data.oMf[toe].translation[2] - data.oMf[heel].translation[2]
    assert 0.0 < height < 0.2
    J = pin.computeFrameJacobian(robot.model, data, q, toe, pin.LOCAL_WORLD_ALIGNED)
    expected = J[2] * 1.0 * math.exp(-100.0 * height)
    np.testing.assert_allclose(controller.scuff_force(q, heel), expected, rtol=1e-12, atol=1e-15)


def test_an_unknown_scuff_point_is_named_with_the_contact_points(kneed):
    with pytest.raises(InputError, match="key 'controller.params.scuff_point': robot 'kneed' has no contact point "
                                         "'ankle' on its legs; its contact points: heel, toe"):
        CONTROLLERS["symmetry"](kneed[0], {**SAGITTAL_CONTROL, "scuff_point": "ankle"})
