"""HZD gaits of the five-link biped built from their pre-impact state (bipedsim.analysis.hzd_gait):
the Bézier end coefficients put both ends of the step on the zero dynamics manifold, and `bipedsim
optimize` finds an admissible periodic gait from a cold start."""

import json
from pathlib import Path

import numpy as np
import pytest

from bipedsim.analysis.hzd_gait import GaitBuilder, GaitOptimizer, GaitProblem
from bipedsim.analysis.poincare import find_fixed_point
from bipedsim.analysis.zero_dynamics import RestrictedMap
from bipedsim.cli import main
from bipedsim.engines.hybrid import HybridModel
from bipedsim.errors import InputError
from bipedsim.io.gait_file import read_gait
from bipedsim.model.robot import load_robot
from bipedsim.model.terrain import Ground
from bipedsim.scenario import load_gait_search, load_scenario
from conftest import walk
from controllers import CONTROLLERS
from controllers.base import ControlInput
from controllers.hzd import HZDController

ROOT = Path(__file__).resolve().parents[1]
OUTPUTS = ["knee_left", "hip_roll_left", "hip_pitch_left", "hip_roll_right", "hip_pitch_right", "knee_right"]
"""Tutorial eq. 70: the six actuated joints."""


def test_both_ends_of_the_step_lie_on_the_zero_dynamics_manifold():
    """Any pre-impact state (here straight legs at +-0.16 rad, the stance leg turning at 1.27 rad/s,
    the torso rolling at 0.4 rad/s): y and dy/dt vanish there and after the impact, and the deadbeat
    correction has nothing to correct."""
    robot = load_robot("five_link")
    model = HybridModel(robot, Ground(0.0, 1.0), CONTROLLERS["passive"](robot, {}))
    builder = GaitBuilder(model, OUTPUTS, "stance_leg_angle", degree=4, settings={"deadbeat_fraction": 0.5})
    x = np.array([0, 0, 0, 0.16, 0, 0, -0.16, 0, 0.4, 0, 0, 1.27, 0, 0, -1.27, 0.0])
    controller = builder.controller(x, np.array([[0.0], [0.0], [0.0], [0.0], [0.0], [0.6]]))
    q, v, q_plus, v_plus = builder.post_impact(x)
    for state in ((q, v), (q_plus, v_plus)):
        y, dy, _, _ = controller.outputs(*state)
        assert np.abs(y).max() < 1e-12 and np.abs(dy).max() < 1e-12
    controller.on_footstrike(ControlInput(0.0, q_plus, v_plus, "left", 0, 0.0, model.first_domain))
    assert np.abs(controller._correction).max() < 1e-12


@pytest.mark.slow
def test_optimize_finds_an_admissible_periodic_gait_from_a_cold_start(tmp_path):
    """`bipedsim optimize fivelink-hzd-unstable` from its [optimize] cold start: a gait at 0.41 m/s (the
    paper's 0.75 leg lengths per second) with every admissibility margin non-negative (normal force and
    impulse, friction, lift-off, 1 cm of clearance, 20 N m), unstable under eq. 70's outputs as in the
    paper, its restricted eigenvalues near the full map's nonzero ones, in a file the scenario walks
    from. Which admissible gait the search ends on depends on its path, and rounding moves the path
    (models/five_link/README.md): on the gait it ends on now the restricted map's eigenvalues are
    1.0948, 1.0116 (pair) against the full map's 1.0879, 1.0118 (pair), 7.6e-3 apart at integration
    tolerance 1e-12 as well (a difference Theorem 15 does not predict, an open question); on
    gaits/eq70.json they agree to 1e-3 (test_the_restricted_map_in_the_stance_leg_chart_has_the_full_maps_
    nonzero_eigenvalues)."""
    out, summary = tmp_path / "gait.json", tmp_path / "summary.json"
    assert main(["optimize", "fivelink-hzd-unstable", "--quiet", "--out", str(out), "--json", str(summary)]) == 0
    gait = read_gait(out)
    assert gait.provenance["admissible"], gait.provenance["message"]
    assert gait.speed_mps == pytest.approx(0.41, rel=1e-6)
    assert min(gait.margins.values()) > -1e-6, gait.margins
    restricted = gait.eigenvalues["restricted map, hybrid engine"]
    full = gait.eigenvalues["full state, hybrid engine"]
    assert restricted[0] > 1.0 and full[0] > 1.0
    np.testing.assert_allclose(restricted, full[:3], atol=1e-2)
    scenario = load_scenario("fivelink-hzd-unstable", [f"controller.gait={out}", "steps=2"])
    assert scenario.initial_coordinates["dpitch_stance"] == pytest.approx(gait.x_minus["dpitch_stance"] + 0.001)
    assert json.loads(summary.read_text())["gait_file"] == str(out)


@pytest.mark.slow
def test_stabilize_makes_the_unstable_orbit_stable_and_writes_the_scenarios_gait(tmp_path):
    """`bipedsim stabilize fivelink-hzd-unstable --output hip_roll_right`: the event-based update leaves
    eq70's orbit where it is (x_minus a fixed point of the closed loop) and moves its eigenvalues inside
    the unit circle, the nonlinear closed loop's as the linearisation A + B K predicts; the gait file it
    writes is models/five_link/gaits/eq70-stabilized.json, which fivelink-hzd walks."""
    out = tmp_path / "stabilized.json"
    assert main(["stabilize", "fivelink-hzd-unstable", "--quiet", "--output", "hip_roll_right", "--out", str(out)]) == 0
    gait, eq70 = read_gait(out), read_gait(ROOT / "models/five_link/gaits/eq70.json")
    assert gait.x_minus == eq70.x_minus and gait.params["bezier"] == eq70.params["bezier"]
    assert eq70.eigenvalues["full state, hybrid engine"][0] > 1
    closed = gait.eigenvalues["full state, hybrid engine, with the event-based update"]
    assert closed[0] < 1
    np.testing.assert_allclose(closed[:3], gait.eigenvalues["linearised, with the event-based update (A + B K)"][:3],
                               atol=1e-3)
    committed = read_gait(ROOT / "models/five_link/gaits/eq70-stabilized.json")
    names = list(gait.x_minus)
    np.testing.assert_allclose([gait.params["event_gains"][n] for n in names],
                               [committed.params["event_gains"][n] for n in names], atol=1e-4)


@pytest.mark.slow
def test_fivelink_hzd_walks_the_stabilized_gait_in_mujoco():
    """Issue #11's scenario: 300 MuJoCo steps from off the orbit at the optimised gait's speed and step
    length (within 10 %), the pelvis heading held by the stance foot's torsional friction: it swings with
    each step (toward the stance side) but does not drift (test_walking.py
    checks convergence, contact and clearance of every stable scenario)."""
    report = walk("fivelink-hzd")
    gait = read_gait(ROOT / "models/five_link/gaits/eq70-stabilized.json")
    steps = report.result.steps
    assert len(steps) == 300 and not report.result.fell
    last = steps[-50:]
    speed, length = np.mean([s.speed for s in last]), np.mean([s.step_length for s in last])
    headings = np.array([s.heading for s in steps])
    drift = headings[-2:].mean() - headings[:2].mean()  # over two steps the pelvis's yaw toward each stance leg cancels
    print(f"fivelink-hzd: speed {speed:.4f} m/s (gait {gait.speed_mps:.4f}), step {length:.4f} m "
          f"(gait {gait.step_length_m:.4f}), heading {headings.min():+.2e} .. {headings.max():+.2e} rad, "
          f"drift over the walk {drift:+.2e} rad")
    assert speed == pytest.approx(gait.speed_mps, rel=0.1) and length == pytest.approx(gait.step_length_m, rel=0.1)
    assert np.ptp(headings) < 0.02 and abs(drift) < 1e-3


@pytest.mark.slow
def test_the_restricted_map_in_the_stance_leg_chart_has_the_full_maps_nonzero_eigenvalues():
    """Theorem 15 on the five-link biped: with the deadbeat correction on, the full-state return map
    sends every section state onto S n Z, so its nonzero eigenvalues are the restricted map's. The
    restricted map is charted by Fig. 6's stance leg angles (eq. 71's theta and q1); the gait is
    models/five_link/gaits/eq70.json."""
    robot = load_robot("five_link")
    gait = json.loads((ROOT / "models/five_link/gaits/eq70.json").read_text())
    x = np.array([gait["x_minus"][n] for n in robot.section_names])
    controller = HZDController(robot, {**gait["params"], "deadbeat_fraction": 0.5})
    # Integrated at 1e-12: at the analysis tolerance 1e-11 the full map's Jacobian carries noise of
    # 1e-3 on this gait (its zero eigenvalues come out up to 1.0e-3), at 1e-12 of 2e-5.
    model = HybridModel(robot, Ground(0.0, 1.0), controller, min_hip_height=0.3, max_step_duration=1.5,
                        tolerance=1e-12)
    rho = RestrictedMap(model, controller, x, chart=["stance_leg_angle", "stance_leg_roll"])
    assert rho.dimension == 3
    # x- is the image of a step integrated at 1e-11: on S n Z to that integration's error (1.5e-10 here)
    assert np.abs(rho.lift(rho.coordinates(x)) - x).max() < 1e-9
    restricted = find_fixed_point(rho, rho.coordinates(x), step=1e-6)
    full = find_fixed_point(model.return_map, x, step=1e-6, neutral=robot.neutral_section_index)
    restricted_magnitudes = np.sort(np.abs(restricted.eigenvalues))[::-1]
    full_magnitudes = np.sort(np.abs(full.eigenvalues))[::-1]
    print(f"restricted {np.round(restricted_magnitudes, 4)}, full {np.round(full_magnitudes[:5], 6)}")
    np.testing.assert_allclose(restricted_magnitudes, full_magnitudes[:3], atol=1e-3)
    assert full_magnitudes[3] < 1e-4
    assert np.abs(rho.lift(restricted.x) - full.x).max() < 1e-6


def test_the_event_based_update_moves_the_next_steps_end_by_the_deviation_and_nothing_on_the_orbit():
    """HZD `event_output`/`event_gains` (Hamed & Grizzle 2014): at the gait's own x- the Bézier stays;
    0.1 rad/s more torso roll rate with a gain of -0.02 moves the swing hip roll's last two coefficients
    by -0.002 rad (its end value, not its end slope); a reset restores them; bad keys are errors."""
    robot = load_robot("five_link")
    gait = read_gait(ROOT / "models/five_link/gaits/eq70.json")
    params = {**gait.params, "event_output": "hip_roll_right", "event_gains": {"dtheta_r": -0.02}}
    controller = HZDController(robot, params)
    model = HybridModel(robot, Ground(0.0, 1.0), controller)
    x = np.array([gait.params["x_minus"][n] for n in robot.section_names])
    alpha = np.array(gait.params["bezier"])
    for dx, shift in ((0.0, 0.0), (0.1, -0.002)):
        x_dev = x.copy()
        x_dev[robot.section_names.index("dtheta_r")] += dx
        q, v = model.state(x_dev)
        controller.on_impact(ControlInput(0.0, q, v, "left", 0, 0.0, model.section))
        expected = alpha.copy()
        expected[3, -2:] += shift
        np.testing.assert_allclose(controller.bezier.alpha, expected, atol=1e-12)
    controller.reset()
    np.testing.assert_array_equal(controller.bezier.alpha, alpha)
    with pytest.raises(InputError, match="event_output': expected one of the outputs"):
        HZDController(robot, {**params, "event_output": "knee"})
    with pytest.raises(InputError, match=r"x_minus.theta_r': missing"):
        HZDController(robot, {**params, "x_minus": {}})


def test_the_gait_search_is_the_same_in_worker_processes():
    """One iteration of the search from fivelink-hzd-unstable's cold start, its Jacobian's columns in
    one process and in two: the same point, bit for bit, and the same count of hybrid-model steps
    (those walked in the workers counted)."""
    search = load_gait_search("fivelink-hzd-unstable")
    robot = load_robot(search.robot)
    model = HybridModel(robot, Ground(0.0, search.friction), CONTROLLERS["passive"](robot, {}),
                        max_step_duration=search.max_step_duration_s, min_hip_height=search.min_hip_height_m,
                        tolerance=search.tolerance)
    builder = GaitBuilder(model, list(search.outputs), search.phase_function, search.degree,
                          settings={**search.settings, "deadbeat_fraction": 0.0})
    problem = GaitProblem(search.speed_mps, search.torque_limit_Nm, search.min_clearance_m)
    found = [GaitOptimizer(builder, problem, search.start, list(search.chart), workers)
             for workers in (1, 2)]
    results = [optimizer.admissible_gait(search.start, max_iterations=1) for optimizer in found]
    assert np.array_equal(results[0].z, results[1].z) and not np.array_equal(results[0].z, search.start)
    assert found[0].evaluations == found[1].evaluations > len(search.start)
