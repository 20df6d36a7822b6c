"""Controlled functional Routhian reduction (tutorial sec. 6, Theorem 16) on the 3D compass with hip
width. On the hybrid model's continuous phase: the lean is almost cyclic, the reduction surface is
invariant and attractive, and on it the sagittal motion is the 2D controlled-symmetry walker's. On the
limit cycle (scenario compass3d-routhian-flat, both engines): the gait is the 2D walker's and the lean
decays by the factor the reduced roll dynamics predict."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bipedsim import runner
from bipedsim.engines.hybrid import HybridModel
from bipedsim.model.robot import load_robot
from bipedsim.model.terrain import Ground
from bipedsim.scenario import load_scenario
from conftest import analysis
from controllers import CONTROLLERS

PARAMS = {"gait_slope_deg": 3.0, "roll_joint": "hip_roll", "alpha": 20.0, "epsilon": 5.0}
# Sagittal start: compass-symmetry-flat's initial state (post-impact, off its limit cycle).
SAGITTAL = np.array([0.27106, -0.27104, -1.0372, -0.3772])
TIMES = np.linspace(0.0, 0.4, 9)


@pytest.fixture(scope="module")
def walker3d():
    robot = load_robot("compass3d")
    controller = CONTROLLERS["routhian"](robot, PARAMS)
    return robot, controller, HybridModel(robot, Ground(0.0, 1.0), controller)


def section_state(robot, controller, roll, droll, sagittal=SAGITTAL):
    x = np.array([roll, sagittal[0], sagittal[1], droll, sagittal[2], sagittal[3]])
    return controller.dynamics.section_state(x, robot.first_domain.constraints)


def on_surface(robot, controller, roll):
    """The state with lean `roll` whose roll rate puts it on the reduction surface y_z = 0."""
    q, v = section_state(robot, controller, roll, 0.0)
    return section_state(robot, controller, roll, -controller.surface_output(q, v))


def flow(model, q, v):
    """The continuous phase from (q, v) sampled at TIMES (no impact happens before 0.4 s)."""
    nq = model.robot.nq
    sol = solve_ivp(model.flow, (0.0, TIMES[-1]), np.concatenate([q, v]), method="DOP853", rtol=1e-11,
                    atol=1e-11, t_eval=TIMES, args=(model.first_domain,))
    assert sol.success
    return [(sol.y[:nq, k], sol.y[nq:, k]) for k in range(len(TIMES))]


def test_the_lean_is_almost_cyclic(walker3d):
    """M_r, the inertia in (roll, theta_stance, theta_swing), does not depend on the roll (eq. 72)."""
    robot, controller, _ = walker3d
    inertias = [controller.reduced_inertia(section_state(robot, controller, roll, 0.0)[0])[0] for roll in (-0.1, 0.0, 0.1)]
    np.testing.assert_allclose(inertias[0], inertias[1], atol=1e-12)
    np.testing.assert_allclose(inertias[2], inertias[1], atol=1e-12)
    assert abs(inertias[1][0, 1]) > 0.05  # the hip width couples lean and sagittal motion


def test_on_the_surface_the_sagittal_motion_is_the_2d_controlled_symmetry_walker(walker3d):
    """Theorem 16: from the surface, y_z stays 0 and (theta, theta_dot) is the solution of the 2D walker
    (the compass with ankles under controlled symmetry) from the same sagittal state."""
    robot, controller, model = walker3d
    robot2d = load_robot("compass_ankle")
    planar = CONTROLLERS["symmetry"](robot2d, {"gait_slope_deg": 3.0, "damped_joints": ["ankle_right"]})
    model2d = HybridModel(robot2d, Ground(0.0, 1.0), planar)
    walk3d = flow(model, *on_surface(robot, controller, -0.05))
    walk2d = flow(model2d, *planar.dynamics.section_state(SAGITTAL, robot2d.first_domain.constraints))
    rolls = []
    for (q3, v3), (q2, v2) in zip(walk3d, walk2d):
        x3, x2 = robot.section_coordinates(q3, v3), robot2d.section_coordinates(q2, v2)
        np.testing.assert_allclose(x3[[1, 2, 4, 5]], x2, atol=1e-8)
        assert abs(controller.surface_output(q3, v3)) < 1e-8
        rolls.append(x3[0])
    assert -0.05 < rolls[-1] < -0.02  # the lean decays toward upright


def test_off_the_surface_y_z_decays_at_epsilon(walker3d):
    """Eq. 86: the correction makes dy_z/dt = -epsilon y_z."""
    robot, controller, model = walker3d
    q, v = section_state(robot, controller, -0.05, 0.2)
    walk = flow(model, q, v)
    y0 = controller.surface_output(q, v)
    assert abs(y0) > 0.05
    for t, (q_t, v_t) in zip(TIMES, walk):
        assert controller.surface_output(q_t, v_t) == pytest.approx(y0 * np.exp(-PARAMS["epsilon"] * t), abs=1e-8)


def test_on_a_slope_the_swing_foot_is_levelled_with_the_ground(walker3d):
    """Told the ground's slope, the controller rotates gravity by the gait's slope minus it, and levels
    the swing foot with the ground: a state turned with the ground (`Robot.rotated`) gets the level
    state's levelling target, its tilt from the ground normal (not the vertical) and its tilting rate."""
    robot, level, _ = walker3d
    tilted = CONTROLLERS["routhian"](robot, {**PARAMS, "ground_slope_deg": 2.0})
    assert (level.gamma_deg, tilted.gamma_deg) == (3.0, 1.0)
    q, v = section_state(robot, level, 0.03, 0.2)
    swing = robot.legs["right"]
    q[swing.ankle_q] += [0.05, -0.03]  # the swing foot tilted and tilting
    v[swing.ankle_v] += [0.5, 0.2]
    q_tilted, v_tilted = robot.rotated(q, v, Ground(np.radians(2.0), 1.0).axes)
    level.dynamics.update_terms(q, v)
    target = level.swing_tilt_acceleration(v)[2]
    assert np.abs(target).max() > 1.0  # the foot turns: its levelling acts
    tilted.dynamics.update_terms(q_tilted, v_tilted)
    np.testing.assert_allclose(tilted.swing_tilt_acceleration(v_tilted)[2], target, atol=1e-9)


@pytest.fixture(scope="module")
def gaits():
    """The hybrid limit cycles of compass3d-routhian-flat and of the 2D walker it reduces to."""
    return {name: analysis(name, "hybrid") for name in ("compass3d-routhian-flat", "compass-symmetry-flat")}


def lean_decay_prediction(gait) -> float:
    """exp(-alpha * integral of dt / D_phi) over the step: the lean's decay on the reduction surface,
    phi_dot = -alpha phi / D_phi (plus the sagittal coupling, which returns each step)."""
    model, controller = gait.setup.hybrid(), gait.setup.controller
    q, v, _ = model.reset(model.section, *model.state(gait.fixed_point.x))
    times = np.linspace(0.0, gait.period, 101)
    sol = solve_ivp(model.flow, (0.0, gait.period), np.concatenate([q, v]), method="DOP853", rtol=1e-9,
                    atol=1e-9, t_eval=times, args=(model.first_domain,))
    D_phi = [controller.reduced_inertia(sol.y[:model.robot.nq, k])[0][0, 0] for k in range(len(times))]
    return float(np.exp(-controller.params["alpha"] * np.trapezoid(1.0 / np.array(D_phi), times)))


@pytest.mark.slow
def test_the_3d_gait_is_the_2d_gait_plus_a_decaying_lean(gaits):
    """On the hybrid model: the sagittal part of the 3D fixed point is the 2D walker's; its eigenvalues
    are the 2D walker's, the lean's decay over a step and the reduction surface's exp(-epsilon T)."""
    walk3d, walk2d = gaits["compass3d-routhian-flat"], gaits["compass-symmetry-flat"]
    x3, x2 = walk3d.fixed_point.x, walk2d.fixed_point.x
    np.testing.assert_allclose(x3[[1, 2, 4, 5]], x2, rtol=2e-3)
    assert abs(x3[0]) < 0.003 and walk3d.period == pytest.approx(walk2d.period, rel=1e-3)
    assert walk3d.violations == []
    lean, surface = lean_decay_prediction(walk3d), np.exp(-PARAMS["epsilon"] * walk3d.period)
    expected = np.sort(np.concatenate([np.abs(walk2d.fixed_point.eigenvalues), [lean, surface]]))
    print(f"3D eigenvalue magnitudes {np.round(np.sort(np.abs(walk3d.fixed_point.eigenvalues)), 4)}, "
          f"2D {np.round(np.abs(walk2d.fixed_point.eigenvalues), 4)}, lean {lean:.4f}, surface {surface:.4f}")
    np.testing.assert_allclose(np.sort(np.abs(walk3d.fixed_point.eigenvalues)), expected, atol=0.01)


@pytest.mark.slow
def test_mujoco_walks_the_2d_mujoco_gait_and_stands_up(gaits):
    """In MuJoCo: from a 0.05 rad lean the 3D walker's sagittal gait is the 2D walker's MuJoCo gait
    within 2 %, and the lean's deviation from the limit cycle shrinks by the hybrid lean factor per step."""
    walk3d, walk2d = (runner.run(load_scenario(name), steps=40).result
                      for name in ("compass3d-routhian-flat", "compass-symmetry-flat"))
    assert not walk3d.fell and not walk2d.fell
    X3 = np.array([s.pre_impact for s in walk3d.steps])
    x2 = walk2d.steps[-1].pre_impact
    relative = np.abs(X3[-1, [1, 2, 4, 5]] - x2) / np.abs(x2)
    periods = [np.mean([s.period for s in walk.steps[-10:]]) for walk in (walk3d, walk2d)]
    lean = X3[:, 0] - X3[-1, 0]
    ratios = lean[1:4] / lean[:3]  # while the deviation is well above the limit cycle's noise
    print(f"sagittal difference to the 2D MuJoCo gait {np.round(100 * relative, 2)} %, periods {np.round(periods, 4)}; "
          f"lean deviations {np.round(lean[:6], 5)}, ratios {np.round(ratios, 3)}")
    assert relative.max() < 0.02 and abs(periods[0] - periods[1]) / periods[1] < 0.02
    assert abs(X3[-1, 0]) < 0.003
    np.testing.assert_allclose(np.abs(ratios), lean_decay_prediction(gaits["compass3d-routhian-flat"]), atol=0.1)
