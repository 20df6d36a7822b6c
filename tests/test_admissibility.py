"""Admissibility conditions (tutorial eqs. 23-26, 34, sec. 4.6) and their reports from the hybrid model."""

import math

import numpy as np
import pytest

from bipedsim.dynamics.admissibility import lock_checks, wrench_checks
from bipedsim.engines.hybrid import HybridModel
from bipedsim.model.constraints import FrameContact, JointLock
from bipedsim.model.terrain import Ground
from controllers import CONTROLLERS

SOLE = FrameContact(label="left flat", kind="flat", frame_id=0, rows=(0, 1, 2, 3, 4, 5), local_axes=True,
                    support=(0.15, 0.05, 0.04, 0.03))


def margins(checks):
    return {c.quantity: c.margin for c in checks}


def test_a_centred_vertical_load_is_admissible():
    checks = wrench_checks(SOLE, np.array([0.0, 0.0, 100.0, 0.0, 0.0, 0.0]), mu=0.7)
    assert len(checks) == 7 and all(c.margin > 0 for c in checks)


def test_a_spherical_foot_bounds_the_moment_about_its_lowest_point():
    """A 1 cm sphere held flat: forward force 30 N at its centre adds 0.3 N m of pitch moment about the
    ground point, so a centre moment of 4.8 N m (limit 0.05 x 100 N) fails there."""
    sphere = FrameContact(label="left flat", kind="flat", frame_id=0, rows=(0, 1, 2, 3, 4, 5), local_axes=False,
                          support=(0.15, 0.05, 0.04, 0.03), sole_depth=0.01)
    wrench = np.array([30.0, 0.0, 100.0, 0.0, 4.8, 0.0])
    assert margins(wrench_checks(SOLE, wrench, mu=0.7))["left flat: m_y < 0.05 normal (ZMP, eq. 26)"] == pytest.approx(0.2)
    assert margins(wrench_checks(sphere, wrench, mu=0.7))["left flat: m_y < 0.05 normal (ZMP, eq. 26)"] == pytest.approx(-0.1)


@pytest.mark.parametrize("wrench, failing", [
    ([0, 0, -1.0, 0, 0, 0], "normal force (eq. 23)"),
    ([60.0, 0, 100.0, 0, 0, 0], "|tangential force x| < mu/sqrt(2) normal (eq. 25)"),
    ([0, -60.0, 100.0, 0, 0, 0], "|tangential force y| < mu/sqrt(2) normal (eq. 25)"),
    ([0, 0, 100.0, 4.5, 0, 0], "m_x < 0.04 normal (ZMP, eq. 26)"),
    ([0, 0, 100.0, -3.5, 0, 0], "m_x > -0.03 normal (ZMP, eq. 26)"),
    ([0, 0, 100.0, 0, 5.5, 0], "m_y < 0.05 normal (ZMP, eq. 26)"),
    ([0, 0, 100.0, 0, -15.5, 0], "m_y > -0.15 normal (ZMP, eq. 26)"),
])
def test_each_condition_fails_on_its_own(wrench, failing):
    result = margins(wrench_checks(SOLE, np.array(wrench, dtype=float), mu=0.7))
    assert result[f"left flat: {failing}"] <= 0
    assert all(m > 0 for q, m in result.items() if q != f"left flat: {failing}" and "normal force" not in failing)


def test_friction_pyramid_margin_uses_mu_over_sqrt2():
    result = margins(wrench_checks(SOLE, np.array([10.0, 0, 100.0, 0, 0, 0]), mu=0.5))
    assert result["left flat: |tangential force x| < mu/sqrt(2) normal (eq. 25)"] == pytest.approx(
        0.5 / math.sqrt(2) * 100 - 10)


def test_one_sided_lock_must_push_into_its_stop():
    lock = JointLock("knee_left lock", v_index=3, pushes=-1)
    assert lock_checks(lock, -2.0)[0].margin == 2.0
    assert lock_checks(lock, 2.0)[0].margin == -2.0
    assert lock_checks(JointLock("x", 0, 0), 5.0) == []


def test_hybrid_model_reports_slipping_with_step_time_and_margin(compass):
    """On ice (mu = 0.1) the compass gait needs more friction than the pyramid allows."""
    model = HybridModel(compass, Ground(math.radians(3.0), 0.1), CONTROLLERS["passive"](compass, {}))
    x = np.array([-0.32338856, 0.2186688, -1.4942049, -1.80567887])  # the 3 deg fixed point
    q, v, impact_checks = model.reset(model.section, *compass.state_from_section(x))
    step = model.step(q, v, step=7)
    slipping = [v for v in step.violations if "tangential force x" in v.quantity]
    assert slipping and slipping[0].step == 7 and slipping[0].margin < 0
    assert slipping[0].domain == "single_support" and 0 <= slipping[0].time < step.duration
    assert "step 7, t = " in str(slipping[0])
    assert any(c.margin < 0 and "impulse" in c.quantity for c in impact_checks)
