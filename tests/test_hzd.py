"""Hybrid zero dynamics on the compass (tutorial sec. 5): input-output linearization, a hybrid
invariant zero dynamics manifold (deadbeat correction), and its restricted Poincaré map (Theorem 15)."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bipedsim.analysis.poincare import find_fixed_point
from bipedsim.analysis.zero_dynamics import RestrictedMap
from bipedsim.engines.hybrid import HybridModel
from bipedsim.model.constraints import FLAT, contact
from bipedsim.model.terrain import Ground
from controllers import CONTROLLERS
from controllers.base import ControlInput
from controllers.bezier import Bezier

GROUND = Ground(math.radians(3.0), 1.0)
PASSIVE_PRE_IMPACT = np.array([-0.32338856, 0.2186688, -1.4942049, -1.80567887])


@pytest.fixture(scope="module")
def hzd(request):
    """Virtual constraint theta_swing = h_d(theta_stance): a degree-8 Bézier fit of the passive 3 deg
    gait with its end slopes, enforced with epsilon = 0.1 s."""
    from bipedsim.model.robot import load_robot

    robot = load_robot("compass")
    passive = HybridModel(robot, GROUND, CONTROLLERS["passive"](robot, {}))
    q, v, _ = passive.reset(passive.section, *robot.state_from_section(PASSIVE_PRE_IMPACT))
    step = passive.step(q, v)
    orbit = solve_ivp(passive.flow, (0, step.duration), np.concatenate([q, v]), args=(passive.first_domain,),
                      t_eval=np.linspace(0, step.duration, 200), rtol=1e-11, atol=1e-11).y
    theta, swing, rates = orbit[2], orbit[3], orbit[6:8]
    span = theta[-1] - theta[0]
    s = (theta - theta[0]) / span
    slopes = (rates[1, 0] / rates[0, 0] * span, rates[1, -1] / rates[0, -1] * span)
    bezier = Bezier.fit(s, swing, 8, end_slopes=slopes)
    controller = CONTROLLERS["hzd"](robot, dict(
        outputs=["theta_right"], phase={"theta_left": 1.0}, theta_plus=float(theta[0]), theta_minus=float(theta[-1]),
        bezier=[bezier.alpha[0].tolist()], epsilon=0.1, kp=1.0, kd=2.0, deadbeat_fraction=0.5))
    model = HybridModel(robot, GROUND, controller)
    x = PASSIVE_PRE_IMPACT
    for _ in range(5):
        x = model.return_map(x)
    return robot, model, controller, find_fixed_point(model.return_map, x)


def test_io_linearization_imposes_the_output_dynamics(hzd):
    """Closed loop: d2y/dt2 = -K_p/eps^2 y - K_d/eps dy/dt at any state (eq. 57)."""
    robot, model, controller, _ = hzd
    q, v = robot.state_from_section(np.array([0.1, -0.2, -1.2, 0.3]))
    u = controller.torques(ControlInput(0.0, q, v, "left", 0, 0.0, model.first_domain))
    a, _ = model.dynamics.constrained_acceleration(q, v, robot.B @ u, model.first_domain.constraints)
    y, dy, J_y, drift = controller.outputs(q, v)
    ddy = J_y @ a + drift
    np.testing.assert_allclose(ddy, -1.0 / 0.1**2 * y - 2.0 / 0.1 * dy, atol=1e-8)


def test_the_zero_dynamics_manifold_is_hybrid_invariant(hzd):
    """On the gait the outputs vanish after the impact (deadbeat correction) and all along the step."""
    robot, model, controller, fp = hzd
    q, v, _ = model.reset(model.section, *robot.state_from_section(fp.x))
    controller.on_footstrike(ControlInput(0.0, q, v, "left", 0, 0.0, model.first_domain))
    y, dy, _, _ = controller.outputs(q, v)
    assert abs(y[0]) < 1e-12 and abs(dy[0]) < 1e-12
    sol = solve_ivp(model.flow, (0, 0.6), np.concatenate([q, v]), args=(model.first_domain,),
                    t_eval=np.linspace(0, 0.6, 25), rtol=1e-11, atol=1e-11)
    outputs = [controller.outputs(yi[:robot.nq], yi[robot.nq:])[:2] for yi in sol.y.T]
    assert max(abs(y[0]) + abs(dy[0]) for y, dy in outputs) < 1e-6


def test_restricted_map_decides_the_gait(hzd):
    """Theorem 15 (4): the Poincaré map of the hybrid zero dynamics factors through rho, so the full
    map's eigenvalues are rho's and zeros, and the fixed points agree."""
    robot, model, controller, fp = hzd
    rho = RestrictedMap(model, controller, fp.x)
    assert rho.dimension == 1
    fp_z = find_fixed_point(rho, rho.coordinates(fp.x))
    np.testing.assert_allclose(rho.lift(fp_z.x), fp.x, atol=1e-8)
    magnitudes = np.sort(np.abs(fp.eigenvalues))[::-1]
    assert magnitudes[0] == pytest.approx(abs(fp_z.eigenvalues[0]), abs=1e-5)
    assert magnitudes[1:].max() < 1e-3
    assert 0 < abs(fp_z.eigenvalues[0]) < 1  # a stable HZD gait


def test_io_linearization_uses_the_active_domains_constraints(hzd):
    """The decoupling matrix and drift come from the constraints of the domain in the controller's input:
    with the stance foot held flat (its rotation held too) the output dynamics is still imposed, under
    that domain's dynamics, and the torque differs from the point-foot domain's."""
    robot, model, controller, _ = hzd
    flat = dataclasses.replace(model.first_domain, name="stance foot flat",
                               constraints=(contact(robot, "left", FLAT, support=(0.1, 0.1, 0.1, 0.1)),))
    q, v = robot.state_from_section(np.array([0.1, -0.2, 0.0, 0.3]))
    torques = {}
    for domain in (model.first_domain, flat):
        u = controller.torques(ControlInput(0.0, q, v, "left", 0, 0.0, domain))
        a, _ = model.dynamics.constrained_acceleration(q, v, robot.B @ u, domain.constraints)
        y, dy, J_y, ddh = controller.outputs(q, v)
        theta_dot = v[robot.joint_index("theta_left")[1]]
        np.testing.assert_allclose(J_y @ a - ddh * theta_dot**2, -1.0 / 0.1**2 * y - 2.0 / 0.1 * dy, atol=1e-8)
        torques[domain.name] = u
    assert abs(torques["stance foot flat"][0] - torques[model.first_domain.name][0]) > 1.0


@pytest.mark.parametrize("degree", [1, 2, 4, 8])
def test_bezier_derivatives_are_the_values_derivatives(degree):
    """`Bezier.evaluate`'s first and second derivatives in s are those of its value (central
    differences), and its ends are the first and last coefficients."""
    alpha = np.random.default_rng(degree).uniform(-1.0, 1.0, (3, degree + 1))
    bezier, s, h = Bezier(alpha), 0.37, 1e-4
    value, first, second = bezier.evaluate(s)
    above, below = bezier.evaluate(s + h)[0], bezier.evaluate(s - h)[0]
    np.testing.assert_allclose(first, (above - below) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(second, (above - 2 * value + below) / h**2, atol=1e-4)
    np.testing.assert_allclose([bezier.evaluate(0.0)[0], bezier.evaluate(1.0)[0]], [alpha[:, 0], alpha[:, -1]], atol=1e-14)
