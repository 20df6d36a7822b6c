"""Walking checks: every scenario walks its steps in MuJoCo, converges, keeps its contacts admissible and
its swing foot off the ground, and agrees with the hybrid model."""

import numpy as np
import pytest

from bipedsim.scenario import available_scenarios, load_scenario
from conftest import analysis, walk

pytestmark = pytest.mark.slow


@pytest.fixture(params=available_scenarios())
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


@pytest.mark.parametrize("name", available_scenarios())
def test_mujoco_and_hybrid_eigenvalues_agree(name):
    scenario = load_scenario(name)
    hybrid, mujoco = (analysis(name, engine) for engine in ("hybrid", "mujoco"))
    modes = compared_modes(hybrid.setup.robot)
    magnitudes = [np.sort(np.abs(np.linalg.eigvals(a.fixed_point.jacobian[np.ix_(modes, modes)])))[::-1]
                  for a in (hybrid, mujoco)]
    print(f"{name}: eigenvalue magnitudes hybrid {np.round(magnitudes[0], 4)}, MuJoCo {np.round(magnitudes[1], 4)}")
    np.testing.assert_allclose(magnitudes[1], magnitudes[0], atol=scenario.eigenvalue_agreement)
    assert mujoco.fixed_point.max_abs_eigenvalue < 1
