"""The MuJoCo loop: stopping rules, and the smooth return map that impact alignment gives."""

import math

import numpy as np
import pinocchio as pin

from bipedsim import runner
from bipedsim.engines.mujoco import Simulation, StopRules
from bipedsim.model.robot import Robot
from bipedsim.model.terrain import Ground
from bipedsim.scenario import available_scenarios, load_scenario
from conftest import FIXTURES
from controllers import CONTROLLERS

COMPASS_PRE_IMPACT = np.array([-0.3256, 0.2209, -1.4985, -1.7920])  # near the MuJoCo limit cycle


def compass_simulation(compass, slope_deg=3.0, **kwargs) -> Simulation:
    return Simulation(compass, Ground(math.radians(slope_deg), 1.0), CONTROLLERS["passive"](compass, {}),
                      control_period=0.001, **kwargs)


def test_a_standing_walker_stalls(compass):
    sim = compass_simulation(compass, slope_deg=0.0, stop=StopRules(max_step_duration=0.5))
    q, v = compass.state_from_section(np.array([0.2, -0.2, 0.0, 0.0]))
    result = sim.run(q, v, 2)
    assert result.fell and result.fall_reason.startswith("no footstrike for 0.5 s at t = 0.50")
    assert result.steps == []


def test_a_tipping_torso_is_a_fall():
    robot = Robot(FIXTURES / "free_biped")
    sim = Simulation(robot, Ground(0.0, 1.0), CONTROLLERS["passive"](robot, {}), control_period=0.001,
                     stop=StopRules(min_hip_height=0.1, max_torso_tilt=0.5))
    q, v = pin.neutral(robot.model), np.zeros(robot.nv)
    v[4] = 4.0  # torso pitch rate, rad/s (body frame)
    result = sim.run(q, v, 3)
    assert result.fell and result.fall_reason.startswith("torso tilted 0.50")


def test_two_step_map_is_smooth_with_impact_alignment(compass):
    """Second differences of the two-step map P(P(x)) along a line are small with aligned impacts and
    large without: the contact-onset jitter of a time-stepping simulator is what alignment removes.
    (One step is not enough: its end state is taken before the impact that jitters.)"""
    direction = np.array([1.0, -1.0, 0.0, 0.0]) * 2e-5

    def roughness(sim):
        values = np.array([sim.run(*compass.state_from_section(COMPASS_PRE_IMPACT + s * direction), 2,
                                   pre_impact=True).steps[1].pre_impact for s in range(-3, 4)])
        return np.abs(np.diff(values, n=2, axis=0)).max()

    aligned, unaligned = roughness(compass_simulation(compass)), roughness(compass_simulation(compass, align_impacts=False))
    assert aligned < 1e-3, aligned
    assert unaligned > 30 * aligned, (aligned, unaligned)


def test_runs_are_deterministic():
    scenario = load_scenario(available_scenarios()[0])
    first, second = runner.run(scenario, steps=5), runner.run(scenario, steps=5)
    for a, b in zip(first.result.steps, second.result.steps):
        np.testing.assert_array_equal(a.pre_impact, b.pre_impact)
        assert a.time == b.time
