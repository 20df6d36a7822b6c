"""The idealized hybrid model of the passive compass gait against Goswami's and Spong's numbers."""

import math

import numpy as np
import pytest

from bipedsim.analysis.poincare import find_fixed_point, jacobian, sorted_eigenvalues
from bipedsim.engines.hybrid import WALKING_TOLERANCE, HybridModel
from bipedsim.model.terrain import Ground
from controllers import CONTROLLERS

# Spong, Holm & Lee (2007): post-impact fixed point on 3 deg, g = 9.8, [q_st, q_sw, dq_st, dq_sw]
# (../shared/REFERENCE.md sec. 1). Our model has g = 9.81: angles are independent of g, rates scale
# with sqrt(g) and the period with 1/sqrt(g) (the passive compass has no other time scale).
SPONG_POST_IMPACT = np.array([0.2187, -0.3234, -1.0918, -0.3772])
G_SCALE = math.sqrt(9.81 / 9.8)
REFERENCE_EIGENVALUES = np.array([-0.200 + 0.545j, -0.200 - 0.545j, 0.132])
REFERENCE_PERIOD = 0.735  # s at g = 9.8


@pytest.fixture(scope="module")
def passive(request):
    from bipedsim.model.robot import load_robot

    robot = load_robot("compass")
    model = HybridModel(robot, Ground(math.radians(3.0), 1.0), CONTROLLERS["passive"](robot, {}))
    q, v = robot.state_from_section(SPONG_POST_IMPACT * [1, 1, G_SCALE, G_SCALE])
    first = model.step(q, v)
    fixed_point = find_fixed_point(model.return_map, robot.section_coordinates(first.q_minus, first.v_minus))
    return robot, model, fixed_point


def test_fixed_point_matches_spong(passive):
    robot, model, fp = passive
    post = model.post_impact(fp.x)
    np.testing.assert_allclose(post[:2], SPONG_POST_IMPACT[:2], atol=1e-3)
    np.testing.assert_allclose(post[2:] / G_SCALE, SPONG_POST_IMPACT[2:], atol=1e-3)
    assert fp.residual < 1e-10


def test_eigenvalues_match_reference(passive):
    _, _, fp = passive
    nonzero = fp.eigenvalues[:3]
    for reference in REFERENCE_EIGENVALUES:
        assert np.abs(nonzero - reference).min() < 1e-2, f"{reference} not among {nonzero}"
    assert abs(fp.eigenvalues[3]) < 1e-6  # the map's image lies on the 3-D guard surface
    assert fp.max_abs_eigenvalue < 1


def test_gait_is_admissible_and_has_the_published_period(passive):
    robot, model, fp = passive
    q, v = robot.state_from_section(fp.x)
    q_plus, v_plus, impact_checks = model.reset(model.section, q, v)
    step = model.step(q_plus, v_plus)
    assert step.violations == []
    assert step.min_normal_force > 0 and step.max_friction_ratio < 1.0
    assert all(check.margin > 0 for check in impact_checks)
    assert any("lift-off" in check.quantity for check in impact_checks)
    assert step.duration * G_SCALE == pytest.approx(REFERENCE_PERIOD, abs=2e-3)


def test_walking_tolerance_keeps_the_gait_and_its_eigenvalues(passive):
    """Walks integrate at WALKING_TOLERANCE (1e-5), analysis at 1e-11: the looser setting settles
    within 1e-5 of the fixed point (measured: 2.6e-6), with the period within 1e-5 s (5.8e-7 s), and
    its return map's central-difference eigenvalues (step 1e-3) are within 1e-3 of the tight ones
    (1.3e-4)."""
    robot, tight, fp = passive
    loose = HybridModel(robot, tight.ground, tight.controller, tolerance=WALKING_TOLERANCE)
    q, v = robot.state_from_section(SPONG_POST_IMPACT * [1, 1, G_SCALE, G_SCALE])
    last = loose.walk(q, v, 60)[-1]
    np.testing.assert_allclose(robot.section_coordinates(last.q_minus, last.v_minus), fp.x, atol=1e-5)
    assert last.duration == pytest.approx(tight.section_to_section(fp.x)[1], abs=1e-5)
    loose_eigenvalues = sorted_eigenvalues(jacobian(loose.return_map, fp.x, 1e-3))
    np.testing.assert_allclose(loose_eigenvalues, fp.eigenvalues, atol=1e-3)


def test_step_growth_is_capped(passive, monkeypatch):
    """The engine caps DOP853's step growth at 2x per accepted step through the solver's `max_step`
    (scipy's own cap is 10x): a scipy that stopped reading it would fail here, not just run slower."""
    from bipedsim.engines import hybrid

    sizes = []

    class Recording(hybrid.DOP853):
        def step(self):
            message = super().step()
            sizes.append(self.step_size)
            return message

    robot, model, fp = passive
    monkeypatch.setattr(hybrid, "DOP853", Recording)
    model.gait_step(fp.x)
    growth = np.array(sizes[1:]) / np.array(sizes[:-1])
    assert len(sizes) > 10 and growth.max() <= 2.0 + 1e-12


def test_passive_single_support_conserves_energy(passive):
    robot, model, fp = passive
    q, v = robot.state_from_section(fp.x)
    q_plus, v_plus, _ = model.reset(model.section, q, v)
    step = model.step(q_plus, v_plus)
    before = model.dynamics.energy(q_plus, v_plus)
    after = model.dynamics.energy(step.q_minus, step.v_minus)
    assert abs(after - before) / abs(before) < 1e-9


def test_steep_slope_makes_the_walker_fall_with_a_reason(passive):
    from bipedsim.errors import Fall

    robot, _, fp = passive
    model = HybridModel(robot, Ground(math.radians(3.0), 1.0), CONTROLLERS["passive"](robot, {}))
    q, v = robot.state_from_section(np.array([0.2, -0.3, -3.0, 0.0]))
    with pytest.raises(Fall, match="hip fell below the minimum height|no impact"):
        for _ in range(5):
            s = model.step(q, v)
            q, v = s.q_next, s.v_next
