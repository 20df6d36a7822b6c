"""MuJoCo events from the robot's domain table, and Poincaré sections at any domain's guard on both engines.

The compass_midswing fixture is models/compass with its one domain cut in two where the swing leg
passes the vertical (a `joint` guard without impact): the same gait, whose Poincaré maps on the two
sections are conjugate, so they have the same nonzero eigenvalues and period."""

import math

import numpy as np
import pinocchio as pin
import pytest

from bipedsim.analysis.poincare import find_fixed_point
from bipedsim.dynamics.admissibility import swing_clearance
from bipedsim.engines.hybrid import HybridModel
from bipedsim.engines.mujoco import Simulation, StopRules
from bipedsim.engines.mujoco.records import JOINT, LIFT_OFF, ONSET
from bipedsim.model.domains import other_leg
from bipedsim.model.robot import Robot
from bipedsim.model.terrain import Ground
from conftest import FIXTURES
from controllers import CONTROLLERS
from controllers.passive import PassiveController

SLOPE = Ground(math.radians(3.0), 1.0)
PRE_IMPACT = np.array([-0.32338856, 0.2186688, -1.4942049, -1.80567887])  # the rigid 3 deg gait


@pytest.fixture(scope="module")
def midswing() -> Robot:
    return Robot(FIXTURES / "compass_midswing")


def engines(robot: Robot, section: str | None):
    passive = CONTROLLERS["passive"](robot, {})
    return (HybridModel(robot, SLOPE, passive, section=section),
            Simulation(robot, SLOPE, passive, control_period=0.001, section=section))


def test_a_run_records_each_contacts_onset_and_lift_off_and_the_guards(midswing):
    """Per step: the former stance foot's lift-off (ending the double support), the swing leg passing the
    vertical (swing_behind's guard, interpolated onto theta_swing = 0), the footstrike (swing_ahead's
    guard, whose state is the step's pre-impact state)."""
    _, sim = engines(midswing, None)
    result = sim.run(*sim.section_state(PRE_IMPACT), 4, pre_impact=True)
    assert not result.fell and len(result.steps) == 4
    assert [e.step for e in result.events if e.guard_of == "swing_ahead"] == [-1, 0, 1, 2, 3]
    for record in result.steps[1:]:  # (the pre-impact start's stance foot is not in contact: no lift-off)
        events = [e for e in result.events if e.step == record.index]
        assert [(e.kind, e.guard_of) for e in events] == [(LIFT_OFF, None), (JOINT, "swing_behind"),
                                                          (ONSET, "swing_ahead")]
        lift_off, vertical, strike = events
        swing = f"{other_leg(record.stance)} foot"
        assert lift_off.what == swing and strike.what == swing  # the former stance foot lifts, swings and lands
        assert strike.time == record.time and np.array_equal(strike.state, record.pre_impact)
        start = record.time - record.period
        assert lift_off.time - start == pytest.approx(record.double_support, abs=1e-3)
        assert abs(vertical.state[1]) < 1e-9 and start < vertical.time < record.time


@pytest.mark.parametrize("engine", ["hybrid", "mujoco"])
def test_a_midswing_section_has_the_footstrike_sections_eigenvalues(midswing, engine):
    """Conjugate Poincaré maps: the same nonzero eigenvalues and period on both sections, on the rigid
    model to Newton's accuracy, in MuJoCo to 0.01 (each map starts its run from a section state whose
    soft contacts are not yet loaded)."""
    results = {}
    for section in ("swing_ahead", "swing_behind"):
        hybrid, sim = engines(midswing, section)
        x0 = PRE_IMPACT
        if section == "swing_behind":
            step = hybrid.step(*hybrid.reset(midswing.relabeling_domain, *hybrid.dynamics.section_state(
                PRE_IMPACT, midswing.relabeling_domain.constraints))[:2])
            x0 = midswing.section_coordinates(step.q_minus, step.v_minus)
        if engine == "hybrid":
            fp = find_fixed_point(hybrid.return_map, x0)
            period = hybrid.section_to_section(fp.x)[1]
        else:
            fp = find_fixed_point(sim.return_map, x0, tol=1e-9, step=1e-5)
            period = sim.section_to_section(fp.x)[1]
        results[section] = (np.sort(np.abs(fp.eigenvalues))[::-1][:3], period, fp)
    (ahead, period_ahead, _), (behind, period_behind, fp_behind) = results["swing_ahead"], results["swing_behind"]
    print(f"{engine}: |eigenvalues| at the footstrike {np.round(ahead, 5)}, at mid-swing {np.round(behind, 5)}; "
          f"periods {period_ahead:.6f} s, {period_behind:.6f} s")
    tolerance = 1e-6 if engine == "hybrid" else 0.01
    np.testing.assert_allclose(behind, ahead, atol=tolerance)
    assert period_behind == pytest.approx(period_ahead, abs=1e-6 if engine == "hybrid" else 1e-3)
    assert abs(fp_behind.x[1]) < 1e-9  # on the section: the swing leg vertical


def test_swing_clearance_is_the_lowest_height_between_rise_and_descent():
    rise_dip_fall = np.array([0.0, 0.01, 0.02, 0.015, 0.004, 0.012, 0.03, 0.01, 0.0])
    assert swing_clearance(rise_dip_fall) == 0.004
    assert swing_clearance(np.array([0.0, 0.02, 0.05, 0.02, 0.0])) == 0.05  # no dip: the apex
    assert swing_clearance(np.array([0.0, 0.01, -0.002, 0.01, 0.0])) == -0.002  # through the ground
    assert math.isnan(swing_clearance(np.array([])))


def test_without_the_scuffing_exemption_the_compass_scuffs_on_both_engines(tmp_path, midswing):
    """The straight-legged compass needs its exemption: with it off its rigid swing foot goes below the
    ground mid-step (a clearance violation) and MuJoCo's swing foot touches the floor there."""
    toml = (FIXTURES / "compass_midswing" / "robot.toml").read_text().replace("scuffing_exemption = true\n", "")
    for name in ("mjcf", "scene"):
        toml = toml.replace(f'{name} = "../../../', f'{name} = "{midswing.directory.resolve().parents[2]}/')
    (tmp_path / "robot.toml").write_text(toml)
    robot = Robot(tmp_path)
    hybrid, sim = engines(robot, None)
    step = hybrid.gait_step(PRE_IMPACT)
    clearance = [v for v in step.violations if "clearance" in v.quantity]
    assert step.swing_clearance < -0.002 and clearance and clearance[0].margin < -0.002
    result = sim.run(*sim.section_state(PRE_IMPACT), 1, pre_impact=True)
    assert result.steps[0].swing_scuffs >= 1 if result.steps else any(e.scuff for e in result.events)


class DomainRecorder(PassiveController):
    """A passive controller that notes the active domain of every input it gets."""

    def __init__(self, robot, params):
        super().__init__(robot, params)
        self.seen: list[tuple[float, str]] = []

    def torques(self, x):
        self.seen.append((x.t, x.domain.name))
        return super().torques(x)


def test_both_engines_give_controllers_the_active_domain(midswing):
    """Until the swing leg passes the vertical the controller is told 'swing_behind', then 'swing_ahead':
    on the hybrid engine every flow evaluation of the first phase comes before those of the second
    (solve_ivp tries times past an event before it locates it) and the second's start at the
    crossing; in MuJoCo each control tick has the domain of its time."""
    hybrid_recorder, mujoco_recorder = DomainRecorder(midswing, {}), DomainRecorder(midswing, {})
    hybrid = HybridModel(midswing, SLOPE, hybrid_recorder)
    start = hybrid.reset(midswing.relabeling_domain, *hybrid.dynamics.section_state(PRE_IMPACT,
                                                                                    midswing.relabeling_domain.constraints))
    hybrid_recorder.seen.clear()
    step = hybrid.step(*start[:2])
    vertical = step.phases[0].t_end
    names = [name for _, name in hybrid_recorder.seen]
    switch = names.index("swing_ahead")
    assert set(names[:switch]) == {"swing_behind"} and set(names[switch:]) == {"swing_ahead"}
    assert min(t for t, name in hybrid_recorder.seen if name == "swing_ahead") == pytest.approx(vertical, abs=1e-12)
    sim = Simulation(midswing, SLOPE, mujoco_recorder, control_period=0.001)
    result = sim.run(*sim.section_state(PRE_IMPACT), 1, pre_impact=True)
    crossing = next(e.time for e in result.events if e.guard_of == "swing_behind")
    ticks = [(t, name) for t, name in mujoco_recorder.seen if 0.0 < t < result.steps[0].time]
    assert {name for t, name in ticks if t < crossing} == {"swing_behind"}
    assert {name for t, name in ticks if t > crossing + 0.001} == {"swing_ahead"}


def test_each_contact_point_has_its_own_sensor_and_events():
    """A foot with a heel and a toe: the biped dropped on its heels rocks onto its toes. Each contact
    point's onset and lift-off is an event of its own; the toe's onset is the 'heel' domain's guard."""
    robot = Robot(FIXTURES / "heel_toe_biped")
    sim = Simulation(robot, Ground(0.0, 1.0), CONTROLLERS["passive"](robot, {}), control_period=0.001,
                     stop=StopRules(min_hip_height=0.1, max_step_duration=0.3))
    assert len(set(sim.ids.sensor_adr)) == 4
    q = pin.neutral(robot.model)
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, -0.1, 0.0)).coeffs()  # leaning back: heels first
    result = sim.run(q, np.zeros(robot.nv), 1)
    assert result.fell and result.fall_reason.startswith("no footstrike")  # it stands, rocking
    first = {}
    for e in result.events:
        first.setdefault((e.kind, e.what), e)
    expected = {("onset", "left toe"), ("onset", "right toe"), ("lift_off", "left heel"), ("lift_off", "right heel")}
    assert expected <= set(first)
    toe, heel = first["onset", "left toe"], first["lift_off", "left heel"]
    assert toe.guard_of == "heel" and 0 < toe.time < heel.time and len(toe.state) == len(robot.section_names)
