"""Gregg's hybrid reduction of the 3D compass (bipedsim.theory.divider) against the 2D compass and against the
3D walker (models/compass3d_divider) on the hybrid engine, the paper's search, and the footstrike and
heading findings (models/compass3d_divider/README.md)."""

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from bipedsim import runner
from bipedsim.analysis.poincare import find_fixed_point
from bipedsim.engines.hybrid import HybridModel
from bipedsim.model.robot import load_robot
from bipedsim.model.terrain import Ground
from bipedsim.scenario import load_scenario
from bipedsim.theory.divider import DividerParameters, ReducedDivider
from controllers import CONTROLLERS

PAPER_INITIAL_CONDITION = np.array([-0.3771, 0.2061, 0.15897, -1.0667])  # (theta_ns, theta_s, rates), sec. 4
# The reduced model's post-impact fixed point for the paper's search (found again by a test below).
GAIT = np.array([-0.368711, 0.229085, -0.216298, -1.139314])
TIMES = np.linspace(0.0, 0.3, 7)  # before the footstrike


def ours(x: np.ndarray, phi: float, phi_dot: float) -> np.ndarray:
    """The walker's section coordinates (phi, theta_stance, theta_swing and rates) of the paper's
    (theta_ns, theta_s, rates) and phi. hip_yaw turns the other way: it is -phi up to a constant
    (pi - phi by eq. 24's geometry); the tests start both at 0."""
    return np.array([-phi, x[1], x[0], -phi_dot, x[3], x[2]])


@pytest.fixture(scope="module")
def divider():
    robot = load_robot("compass3d_divider")
    return robot, HybridModel(robot, Ground(math.radians(4.0), 1.0), CONTROLLERS["passive"](robot, {}))


def test_with_c_zero_it_is_the_2d_compass():
    """c = 0: the reduced model is Goswami's compass (sec. 3.1); its gait and eigenvalues are those of
    models/compass on the hybrid engine (compass-passive-slope: m = 5, M = 10, g = 9.81, 3 deg)."""
    compass = runner.analyze(load_scenario("compass-passive-slope"), "hybrid")
    reduced = ReducedDivider(DividerParameters(m=5.0, M=10.0, a=0.5, b=0.5, g=9.81, slope=math.radians(3.0), c=0.0))
    fp = find_fixed_point(reduced.return_map, compass.post_impact[[1, 0, 3, 2]])
    np.testing.assert_allclose(fp.x, compass.post_impact[[1, 0, 3, 2]], atol=1e-8)
    np.testing.assert_allclose(np.abs(fp.eigenvalues), np.abs(compass.fixed_point.eigenvalues), atol=1e-6)


def test_the_3d_model_is_the_constrained_lagrangian(divider):
    """Pinocchio's inertia of the walker on its pivot, in (phi, theta_s, theta_ns), is eq. 10:
    blockdiag(m2, M_1) with m2 of eq. 13 and M_1 of eq. 32."""
    robot, model = divider
    reduced = ReducedDivider(DividerParameters.of_paper_search())
    p = reduced.params
    for theta in ([-0.3, 0.2], [0.25, -0.1], [0.05, 0.4]):
        x = np.array([0.0, theta[1], theta[0], 0.0, 0.0, 0.0])
        q, _ = model.dynamics.section_state(x, model.first_domain.constraints)
        N = model.dynamics.velocity_basis(q, model.first_domain.constraints, robot.section_velocity_index)
        inertia = N.T @ model.dynamics.mass_matrix(q) @ N
        coupling = -p.m * p.a**2 * p.beta * (1 + p.beta) * math.cos(theta[0] - theta[1])
        expected = np.array([[reduced.m2(np.array(theta)), 0.0, 0.0],
                             [0.0, p.m * p.a**2 * p.stance_inertia, coupling],
                             [0.0, coupling, p.m * p.b**2]])
        np.testing.assert_allclose(inertia, expected, atol=1e-6)


@pytest.mark.parametrize("c", [0.01, 1.0])
def test_reduced_solutions_are_3d_solutions(divider, c):
    """Appendix B, Lemma 2.1: the reduced model's theta(t), rebuilt by phi_dot = c / m2 (eqs. 16-17), is
    the 3D walker's motion from the same state (on the hybrid engine). c = 1 makes the augmented term
    matter: theta differs from the c = 0 motion."""
    robot, model = divider
    reduced = ReducedDivider(DividerParameters.of_paper_search(c))
    q, v = model.dynamics.section_state(ours(GAIT, 0.0, reduced.phi_rate(GAIT[:2])), model.first_domain.constraints)
    walk3d = solve_ivp(model.flow, (0.0, TIMES[-1]), np.concatenate([q, v]), method="DOP853", rtol=1e-11,
                       atol=1e-11, t_eval=TIMES, args=(model.first_domain,))
    walk2d = solve_ivp(reduced.flow, (0.0, TIMES[-1]), np.concatenate([GAIT, [0.0]]), method="DOP853",
                       rtol=1e-11, atol=1e-11, t_eval=TIMES)
    for k in range(len(TIMES)):
        x3d = robot.section_coordinates(walk3d.y[:robot.nq, k], walk3d.y[robot.nq:, k])
        y = walk2d.y[:, k]
        np.testing.assert_allclose(x3d, ours(y[:4], y[4], reduced.phi_rate(y[:2])), rtol=1e-7, atol=1e-8)
    planar = solve_ivp(ReducedDivider(DividerParameters.of_paper_search(0.0)).flow, (0.0, TIMES[-1]),
                       np.concatenate([GAIT, [0.0]]), method="DOP853", rtol=1e-11, atol=1e-11)
    assert (np.abs(walk2d.y[:4, -1] - planar.y[:4, -1]).max() > 1e-4) == (c >= 1.0)


def angular_momentum_about(robot, q, v, point):
    """The walker's angular momentum about a point fixed in the world, kg m^2/s."""
    data = robot.model.createData()
    h = pin.computeCentroidalMomentum(robot.model, data, q, v)
    return h.angular + np.cross(data.com[0] - point, h.linear)


@pytest.mark.parametrize("c", [0.01, 1.0])
def test_the_rigid_footstrike_and_eqs_19_43(divider, c):
    """At a footstrike heading downhill: the 3D rigid impact (hybrid engine) gives the rates of eq. 19
    and keeps phi (not eq. 18's phi - pi), conserves the angular momentum about the vertical through
    the landing foot (the model holds the legs' plane vertical, as eq. 31 does, so only that
    component), and so does not carry c through as eq. 43 assumes: it turns c into -0.56 c."""
    robot, model = divider
    reduced = ReducedDivider(DividerParameters.of_paper_search(c))
    x_minus, phi_minus, _ = reduced.step(GAIT)
    q, v = model.dynamics.section_state(ours(x_minus, 0.0, reduced.phi_rate(x_minus[:2])),
                                        model.first_domain.constraints)
    landing_foot = model.dynamics.frame_position(q, robot.legs["right"].frame_id)
    q_plus, v_plus, checks = model.reset(model.section, q, v)
    x3d = robot.section_coordinates(q_plus, v_plus)
    x_plus, phi_plus = reduced.impact(x_minus, phi_minus)
    np.testing.assert_allclose(x3d[[1, 2, 4, 5]], ours(x_plus, 0.0, 0.0)[[1, 2, 4, 5]], atol=1e-9)
    assert x3d[0] == pytest.approx(0.0, abs=1e-12) and phi_plus == pytest.approx(phi_minus - math.pi)
    assert all(check.margin > 0 for check in checks)
    assert angular_momentum_about(robot, q_plus, v_plus, landing_foot)[2] == pytest.approx(
        angular_momentum_about(robot, q, v, landing_foot)[2], abs=1e-10)
    c_plus = -reduced.m2(x_plus[:2]) * x3d[3]  # hip_yaw turns the other way
    print(f"c = {c}: after the rigid footstrike c = {c_plus:.6g} (eq. 43: {c})")
    assert c_plus / c == pytest.approx(-0.563, abs=0.005)


def test_the_papers_search():
    """Sec. 4 (gamma = 4 deg, mu = 2, beta = 1, a = 0.5, m = 89, c = 0.01): the reduced model has a
    stable period-one gait, the 2D gait to 1e-4 (c is tiny); the paper's initial condition is not a
    post-impact state of a 4 degree slope, and the reduced model walks from it onto that gait. c = 1
    destabilizes the gait."""
    reduced = ReducedDivider(DividerParameters.of_paper_search())
    fp = find_fixed_point(reduced.return_map, PAPER_INITIAL_CONDITION)
    planar = find_fixed_point(ReducedDivider(DividerParameters.of_paper_search(0.0)).return_map, fp.x)
    x_minus, phi_minus, duration = reduced.step(fp.x)
    print(f"fixed point (theta_ns, theta_s, rates) {np.round(fp.x, 5)} against the paper's initial condition "
          f"{PAPER_INITIAL_CONDITION}; |eigenvalues| {np.round(np.abs(fp.eigenvalues), 4)}; period "
          f"{duration:.4f} s; phi turns {phi_minus:.5f} rad per step (then eq. 18 subtracts pi)")
    np.testing.assert_allclose(fp.x, GAIT, atol=1e-6)
    assert fp.max_abs_eigenvalue < 1 and np.abs(fp.x - planar.x).max() < 1e-4
    assert reduced.guard(0.0, PAPER_INITIAL_CONDITION) == pytest.approx(-0.0314, abs=1e-4)
    x, phi = PAPER_INITIAL_CONDITION, -math.pi / 2
    for _ in range(40):
        x, phi = reduced.impact(*reduced.step(x, phi)[:2])
    np.testing.assert_allclose(x, fp.x, atol=1e-6)
    kicking = ReducedDivider(DividerParameters.of_paper_search(1.0))
    assert find_fixed_point(kicking.return_map, fp.x).max_abs_eigenvalue > 1


@pytest.fixture(scope="module")
def heading_modes():
    """The (phi, phi_dot) block of each engine's Poincare Jacobian at the gait of compass3d-divider."""
    scenario = load_scenario("compass3d-divider")
    blocks = {}
    for engine in ("hybrid", "mujoco"):
        J = runner.analyze(scenario, engine).fixed_point.jacobian
        blocks[engine] = J[np.ix_([0, 3], [0, 3])]
        assert np.abs(J[np.ix_([0, 3], [1, 2, 4, 5])]).max() < 1e-6  # the heading decouples from theta
    return blocks


def test_headings(heading_modes):
    """The rigid model cannot turn the walker at a footstrike (the heading's eigenvalue is 1, the yaw
    momentum's -0.56); MuJoCo's soft footstrike, with both feet loaded for a moment on the slope, turns
    it back toward downhill: both heading modes inside the unit circle."""
    hybrid, mujoco = heading_modes["hybrid"], heading_modes["mujoco"]
    print(f"heading block: hybrid {np.round(hybrid, 4).tolist()}, MuJoCo {np.round(mujoco, 4).tolist()}; "
          f"MuJoCo |eigenvalues| {np.round(np.abs(np.linalg.eigvals(mujoco)), 4)}")
    np.testing.assert_allclose(hybrid[:, 0], [1.0, 0.0], atol=1e-6)
    assert hybrid[1, 1] == pytest.approx(-0.563, abs=0.005)
    assert np.abs(np.linalg.eigvals(mujoco)).max() < 0.9 and mujoco[0, 0] < 0.9
