"""A two-domain hybrid cycle with joint guards, knee locks and a knee-strike impact (tutorial sec. 6.1),
on the planar passive kneed walker fixture."""

import shutil

import numpy as np
import pinocchio as pin
import pytest

from bipedsim.analysis.poincare import find_fixed_point
from bipedsim.engines.hybrid import HybridModel
from bipedsim.engines.mujoco.loop import Simulation
from bipedsim.engines.mujoco.records import domain_durations, domain_shares
from bipedsim.model.robot import Robot
from bipedsim.model.terrain import Ground
from conftest import FIXTURES
from controllers import CONTROLLERS

SLOPE = 0.0504  # rad
POST_HEEL_STRIKE = np.array([0.1877, -0.2884, 0.0, 0.0, -1.1014, -0.0399, 0.0, 0.0])  # near the gait


def kneed_model(directory=FIXTURES / "kneed_walker") -> tuple[Robot, HybridModel]:
    robot = Robot(directory)
    return robot, HybridModel(robot, Ground(SLOPE, 1.0), CONTROLLERS["passive"](robot, {}))


@pytest.fixture(scope="module")
def kneed():
    robot, model = kneed_model()
    q, v = robot.state_from_section(POST_HEEL_STRIKE)
    for _ in range(10):
        s = model.step(q, v)
        q, v = s.q_next, s.v_next
    fp = find_fixed_point(model.return_map, robot.section_coordinates(s.q_minus, s.v_minus))
    return robot, model, fp


def test_a_step_visits_knee_strike_then_heel_strike(kneed):
    robot, model, fp = kneed
    q, v, _ = model.reset(model.section, *robot.state_from_section(fp.x))
    step = model.step(q, v)
    assert [p.domain for p in step.phases] == ["knee_free", "knee_locked"]
    knee_strike = step.phases[0].t_end
    assert 0.2 < knee_strike < step.duration
    assert step.violations == []


def test_the_gait_is_a_stable_fixed_point_with_straight_knees_at_heel_strike(kneed):
    robot, model, fp = kneed
    assert fp.residual < 1e-10 and fp.max_abs_eigenvalue < 1
    knees = [robot.section_names.index(n) for n in ("knee_stance", "knee_swing", "dknee_stance", "dknee_swing")]
    np.testing.assert_allclose(fp.x[knees], 0.0, atol=1e-12)


def test_knee_strike_conserves_angular_momentum_about_the_stance_foot(kneed):
    """The knee strike is internal: with the stance foot pinned, angular momentum about it is conserved."""
    robot, model, fp = kneed
    q, v, _ = model.reset(model.section, *robot.state_from_section(fp.x))
    step = model.step(q, v, stop=model.domains["knee_free"])
    q_strike, v_minus = step.q_minus, step.v_minus
    _, v_plus, _ = model.reset(model.domains["knee_free"], q_strike, v_minus)
    data = robot.model.createData()
    foot = model.dynamics.frame_position(q_strike, robot.legs["left"].frame_id)

    def momentum(v):
        pin.computeCentroidalMomentum(robot.model, data, q_strike, v)
        return data.hg.angular + np.cross(pin.centerOfMass(robot.model, data, q_strike) - foot, data.hg.linear)

    np.testing.assert_allclose(momentum(v_plus), momentum(v_minus), atol=1e-10)
    knee = robot.joint_index("knee_right")[1]
    assert abs(v_minus[knee]) > 0.1 and abs(v_plus[knee]) < 1e-12


def test_a_one_sided_knee_stop_lets_the_stance_knee_buckle(kneed, tmp_path):
    """With stops instead of latches, the report shows the stance knee's locking torque pulling
    early in stance: a passive kneed walker needs a knee latch."""
    robot, _, fp = kneed
    copy = shutil.copytree(FIXTURES / "kneed_walker", tmp_path / "kneed_walker")
    toml = copy / "robot.toml"
    toml.write_text(toml.read_text().replace("pushes = 0", "pushes = 1"))
    robot_stops, model = kneed_model(copy)
    q, v, _ = model.reset(model.section, *robot_stops.state_from_section(fp.x))
    buckling = [v for v in model.step(q, v).violations if v.quantity == "knee_left lock: locking torque against the stop"]
    assert buckling and buckling[0].domain == "knee_free" and buckling[0].time < 0.2 and buckling[0].margin < 0


def test_the_knee_strike_section_has_the_same_gait_and_eigenvalues(kneed):
    """Poincaré maps on two sections of one orbit are conjugate: same nonzero eigenvalues and period."""
    robot, heel_model, fp_heel = kneed
    knee_model = HybridModel(robot, Ground(SLOPE, 1.0), CONTROLLERS["passive"](robot, {}), section="knee_free")
    q, v, _ = heel_model.reset(heel_model.section, *robot.state_from_section(fp_heel.x))
    heel_step = heel_model.step(q, v, stop=knee_model.section)
    fp_knee = find_fixed_point(knee_model.return_map, robot.section_coordinates(heel_step.q_minus, heel_step.v_minus))
    np.testing.assert_allclose(fp_knee.x, robot.section_coordinates(heel_step.q_minus, heel_step.v_minus), atol=1e-8)
    big = lambda fp: np.sort(np.abs(fp.eigenvalues))[::-1][:3]
    np.testing.assert_allclose(big(fp_knee), big(fp_heel), atol=1e-5)
    assert knee_model.section_to_section(fp_knee.x)[1] == pytest.approx(heel_step.duration, abs=1e-8)


def test_mujoco_latches_the_knees_at_the_knee_strike_and_walks_the_hybrid_gait(kneed):
    """In MuJoCo the domains' knee locks are joint equalities switched on at the knee-strike event and
    off at the footstrike that releases them: 60 steps from the hybrid fixed point, each with its
    knee strike (a joint guard event) before its footstrike, the knees within 0.01 rad of straight at every footstrike and
    the stance knee straight at every knee strike, the period within 3 % of the hybrid model's."""
    robot, model, fp = kneed
    q, v, _ = model.reset(model.section, *robot.state_from_section(fp.x))
    hybrid = model.step(q, v)
    run = Simulation(robot, Ground(SLOPE, 1.0), model.controller, 0.0005).run(q, v, 60)
    assert not run.fell and len(run.steps) == 60
    guards = [(e.guard_of, e.step) for e in run.events if e.guard_of]
    assert guards == [(name, k) for k in range(60) for name in ("knee_free", "knee_locked")]
    knees = [robot.section_names.index(n) for n in ("knee_stance", "knee_swing")]
    for event in run.events:
        if event.guard_of == "knee_locked":
            assert np.abs(event.state[knees]).max() < 1e-2
        elif event.guard_of == "knee_free":
            assert abs(event.state[knees[0]]) < 1e-2
    assert np.mean([s.period for s in run.steps[-10:]]) == pytest.approx(hybrid.duration, rel=0.03)  # 2.2 % shorter


def test_each_domains_share_of_the_step_is_reported_on_both_engines(kneed, tmp_path):
    """A run's steps record the time spent in each domain, from its guard events; an analysis gives
    each domain's share of the period on its orbit. On the kneed walker the knee strike comes at 61.8 %
    of the rigid step (0.3487 of 0.5643 s) and at 63.3 % of MuJoCo's, whose knee-locked phase is shorter."""
    robot, model, fp = kneed
    q, v, _ = model.reset(model.section, *robot.state_from_section(fp.x))
    run = Simulation(robot, Ground(SLOPE, 1.0), model.controller, 0.0005).run(q, v, 12)
    durations = [domain_durations(r.time - r.period, [e for e in run.events if e.step == r.index]) for r in run.steps]
    for r, d in zip(run.steps, durations):
        assert list(d) == ["knee_free", "knee_locked"] and sum(d.values()) == pytest.approx(r.period, abs=1e-12)
    hybrid_step = model.step(q, v)
    rigid = domain_shares([{p.domain: p.t_end - p.t_start for p in hybrid_step.phases}])
    mujoco = domain_shares(durations[-5:])
    assert rigid["knee_free"] == pytest.approx(0.618, abs=0.002)
    assert mujoco["knee_free"] == pytest.approx(rigid["knee_free"], abs=0.02)  # 63.3 %: a shorter knee-locked phase
