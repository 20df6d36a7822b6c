"""Walking checks: every scenario with a stable orbit (`checks.orbit`, the default) walks its steps in
MuJoCo, converges, keeps its contacts admissible and its swing foot off the ground, and agrees with the
hybrid model; every scenario with an unstable one has a hybrid fixed point outside the unit circle and
does not converge in MuJoCo: it falls or drifts away from that fixed point."""

import numpy as np
import pytest

from bipedsim import runner
from bipedsim.scenario import available_scenarios, load_scenario
from conftest import analysis, walk

pytestmark = pytest.mark.slow

STABLE = tuple(n for n in available_scenarios() if load_scenario(n).orbit == "stable")
UNSTABLE = tuple(n for n in available_scenarios() if load_scenario(n).orbit == "unstable")


@pytest.fixture(params=STABLE)
def walked(request):
    return load_scenario(request.param), walk(request.param)


def test_walks_every_step_without_falling(walked):
    scenario, report = walked
    assert not report.result.fell, report.result.fall_reason
    assert len(report.result.steps) == scenario.steps


def test_converges_on_the_poincare_section(walked):
    scenario, report = walked
    X = np.array([s.pre_impact for s in report.result.steps])
    change = np.abs(np.diff(X[-scenario.window - 1:], axis=0)).max()
    assert change < scenario.tolerance, f"step-to-step change {change:.2e} over the last {scenario.window} steps"
    assert report.verdict.converged and report.verdict.period == 1


def test_contact_stays_admissible(walked):
    scenario, report = walked
    steps = report.result.steps
    assert min(s.min_normal_force for s in steps) > 0, "the stance foot lost contact in single support"
    assert max(s.max_friction_ratio for s in steps) < scenario.friction, "the stance foot would slip"


def test_the_swing_foot_clears_the_ground_unless_exempt(walked):
    """Contact honesty: a robot with knees keeps its swing foot's contact on and must not scuff; only the
    straight-legged compass walkers pass theirs through the ground (their scuffing exemption)."""
    scenario, report = walked
    summary = report.summary()
    print(f"{scenario.name}: swing clearance {1000 * summary['min_swing_clearance_m']:.2f} mm, "
          f"{summary['swing_scuffs']} scuffs, exemption {summary['scuffing_exemption']}")
    if report.setup.robot.scuffing_exemption:
        assert summary["min_swing_clearance_m"] < 0  # what the exemption is for
        assert not report.setup.robot.leg_roles["left"].get("knee")
    else:
        assert summary["swing_scuffs"] == 0 and summary["min_swing_clearance_m"] > 0


def test_agrees_with_the_hybrid_fixed_point(walked):
    scenario, report = walked
    hybrid = analysis(scenario.name, "hybrid")
    mujoco_x = report.result.steps[-1].pre_impact
    relative = np.abs(mujoco_x - hybrid.fixed_point.x) / comparison_scale(hybrid.fixed_point.x)
    period = np.mean([s.period for s in report.result.steps[-scenario.window:]])
    print(f"{scenario.name}: relative difference to the hybrid fixed point "
          f"{dict(zip(report.setup.robot.section_names, np.round(100 * relative, 2)))} %, "
          f"period {period:.5f} s vs {hybrid.period:.5f} s")
    assert relative.max() < scenario.hybrid_agreement
    assert abs(period - hybrid.period) / hybrid.period < scenario.hybrid_agreement


def comparison_scale(x: np.ndarray) -> np.ndarray:
    """|x_i|, but at least a tenth of the largest coordinate of its kind (section angles, then their
    rates): a coordinate near zero at the fixed point (the lean of an upright 3D walker) is compared
    with the size of the gait, not divided by almost nothing."""
    angles, rates = np.split(np.abs(x), 2)
    return np.concatenate([np.maximum(angles, 0.1 * angles.max()), np.maximum(rates, 0.1 * rates.max())])


def compared_modes(robot) -> np.ndarray:
    """The section coordinates whose Poincare modes both engines must agree on: all but a free heading
    and its rate. A rigid footstrike cannot turn a walker that is not turning, MuJoCo's soft one can
    (models/compass3d_divider/README.md); tests/test_divider.py checks those modes."""
    n = len(robot.section_names) // 2
    heading = list(robot.neutral_section_index)
    return np.setdiff1d(np.arange(2 * n), heading + [i + n for i in heading])


@pytest.mark.parametrize("name", STABLE)
def test_mujoco_and_hybrid_eigenvalues_agree(name):
    scenario = load_scenario(name)
    hybrid, mujoco = (analysis(name, engine) for engine in ("hybrid", "mujoco"))
    modes = compared_modes(hybrid.setup.robot)
    magnitudes = [np.sort(np.abs(np.linalg.eigvals(a.fixed_point.jacobian[np.ix_(modes, modes)])))[::-1]
                  for a in (hybrid, mujoco)]
    print(f"{name}: eigenvalue magnitudes hybrid {np.round(magnitudes[0], 4)}, MuJoCo {np.round(magnitudes[1], 4)}")
    np.testing.assert_allclose(magnitudes[1], magnitudes[0], atol=scenario.eigenvalue_agreement)
    assert mujoco.fixed_point.max_abs_eigenvalue < 1


# ------------------------------------------------------------------------------------------ unstable orbits
@pytest.mark.parametrize("name", UNSTABLE)
def test_an_unstable_orbit_has_an_eigenvalue_outside_the_unit_circle(name):
    """`bipedsim analyze NAME --engine hybrid` finds the orbit (Newton needs no stable walk) and it is unstable."""
    hybrid = analysis(name, "hybrid")
    print(f"{name}: hybrid eigenvalue magnitudes {np.round(np.abs(hybrid.fixed_point.eigenvalues[:4]), 4)}, "
          f"residual {hybrid.fixed_point.residual:.1e}")
    assert hybrid.fixed_point.residual < 1e-9
    assert hybrid.fixed_point.max_abs_eigenvalue > 1


def drift(name: str, states: np.ndarray) -> np.ndarray:
    """Each pre-impact state's distance to the hybrid fixed point (max norm)."""
    return np.abs(states - analysis(name, "hybrid").fixed_point.x).max(axis=1)


@pytest.mark.parametrize("name", UNSTABLE)
def test_an_unstable_orbit_falls_or_drifts_away_in_mujoco(name):
    """What the eigenvalue predicts: the MuJoCo run from the stated perturbation does not converge, and one of
    its pre-impact states gets farther than checks.drift from the hybrid fixed point, whether it then falls
    (the run's verdict says so) or walks on."""
    scenario, report = load_scenario(name), walk(name)
    distance = drift(name, np.array([s.pre_impact for s in report.result.steps]))
    print(f"{name}: {len(distance)} steps, fall: {report.result.fall_reason}; distance to the hybrid fixed point "
          f"per step {np.round(distance, 3)}")
    assert not report.verdict.converged
    assert len(distance) and distance.max() > scenario.drift, "it fell or stopped without leaving the orbit"


@pytest.mark.parametrize("name", UNSTABLE)
def test_an_unstable_orbit_drifts_away_on_the_hybrid_model_too(name):
    """The rigid model itself, from the same start, leaves its orbit: the instability is the orbit's, not the
    soft contact's. The distance to the fixed point grows step over step until it passes checks.drift."""
    scenario = load_scenario(name)
    built, _, walked_steps, fell = runner.hybrid_walk(scenario)
    states = np.array([built.robot.section_coordinates(s.q_minus, s.v_minus) for s in walked_steps])
    distance = drift(name, states)
    print(f"{name}: hybrid walk of {len(distance)} steps, fall: {fell}; distance per step {np.round(distance, 3)}")
    assert distance.max() > scenario.drift
    first = int(np.argmax(distance > scenario.drift))
    assert distance[first] > 2 * distance[0], "it left the orbit, not only started off it"
