"""Controlled symmetries (Spong & Bullo 2005; tutorial sec. 6.3) on the compass with ankles: on any
slope the controlled walker moves as the passive one on the slope it is made to feel. The scenario
sets only the ground's slope and the gait's: the controller takes the ground's from the scene, and
the initial state, measured from the ground normal, starts the same gait on every slope."""

import math

import numpy as np
import pytest

from bipedsim import runner
from bipedsim.analysis.poincare import find_fixed_point
from bipedsim.engines.hybrid import HybridModel
from bipedsim.engines.mujoco import Simulation
from bipedsim.model.robot import load_robot
from bipedsim.model.terrain import Ground
from bipedsim.scenario import load_scenario
from conftest import analysis
from controllers import CONTROLLERS

TARGET_DEG = 3.0  # the passive gait every controlled walker is made to walk
SLOPES_DEG = [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0, 4.0]
GUESS = np.array([-0.3237, 0.2190, -1.5012, -1.8008])  # near the passive 3 deg fixed point
SCENARIO = "compass-symmetry-flat"
WALKED_SLOPES_DEG = [-2.0, 4.0]  # the ends of the range where the hybrid gait is admissible with mu = 1.2
MUJOCO_STEPS = 40


def rotation(slope_deg: float) -> np.ndarray:
    """Add to section coordinates to express leg angles from the ground normal instead of the vertical."""
    return np.array([math.radians(slope_deg)] * 2 + [0.0, 0.0])


def controlled(slope_deg: float, friction: float = 1.0) -> tuple:
    robot = load_robot("compass_ankle")
    controller = CONTROLLERS["symmetry"](robot, {"gait_slope_deg": TARGET_DEG, "ground_slope_deg": slope_deg,
                                                  "damped_joints": ["ankle_right"]})
    ground = Ground(math.radians(slope_deg), friction)
    return robot, ground, controller, HybridModel(robot, ground, controller)


@pytest.fixture(scope="module")
def passive_gait():
    """The passive gait on 3 deg (gamma = 0: no shaping, only the swing ankle's damping)."""
    *_, model = controlled(TARGET_DEG)
    return find_fixed_point(model.return_map, GUESS)


@pytest.mark.parametrize("slope_deg", SLOPES_DEG)
def test_every_slope_gives_the_passive_3_degree_gait(passive_gait, slope_deg):
    """The theorem on the hybrid model: fixed point and eigenvalues of the controlled walker equal the
    passive ones, leg angles measured from the ground normal."""
    *_, model = controlled(slope_deg, friction=1.2)
    fp = find_fixed_point(model.return_map, passive_gait.x + rotation(TARGET_DEG) - rotation(slope_deg))
    difference = np.abs(fp.x + rotation(slope_deg) - passive_gait.x - rotation(TARGET_DEG)).max()
    violations = model.gait_step(fp.x).violations
    print(f"slope {slope_deg:+.0f} deg: the rotated passive fixed point maps to itself to {fp.residual:.1e} "
          f"(Newton moved it {difference:.1e}); violations: {[str(v) for v in violations] or 'none'}")
    assert difference < 1e-6 and fp.residual < 1e-10
    np.testing.assert_allclose(np.abs(fp.eigenvalues), np.abs(passive_gait.eigenvalues), atol=1e-5)
    if slope_deg >= -2.0:
        assert violations == []
    else:  # uphill 3 deg the ankle torque needs more than a foot reaching 10 cm in front of the ankle
        assert [v.quantity for v in violations] == ["left flat: m_y < 0.1 normal (ZMP, eq. 26)"]


def test_mujoco_flat_gait_is_the_mujoco_passive_gait_rotated(passive_gait):
    """The same theorem in MuJoCo, soft contact included: flat ground with shaping against the passive
    3 deg slope, each walked 120 steps from the rigid fixed point, compared in the ground frame."""
    converged = {}
    for slope_deg in (0.0, TARGET_DEG):
        robot, ground, controller, _ = controlled(slope_deg)
        sim = Simulation(robot, ground, controller, control_period=0.001)
        x0 = passive_gait.x + rotation(TARGET_DEG) - rotation(slope_deg)
        result = sim.run(*sim.section_state(x0), 120, pre_impact=True)
        assert not result.fell, result.fall_reason
        converged[slope_deg] = result.steps[-1].pre_impact + rotation(slope_deg)
    relative = np.abs(converged[0.0] - converged[TARGET_DEG]) / np.abs(converged[TARGET_DEG])
    print(f"MuJoCo flat vs passive 3 deg (ground frame): relative differences {np.round(100 * relative, 3)} %")
    assert relative.max() < 0.02


def from_ground_normal(built: runner.Setup, x: np.ndarray) -> np.ndarray:
    """Section coordinates x of a pre-impact state (the world's) measured from the ground normal: its
    full state turned back with the ground onto level ground."""
    q, v = built.hybrid().dynamics.section_state(x, built.robot.relabeling_domain.constraints)
    return built.robot.section_coordinates(*built.robot.rotated(q, v, built.ground.axes.T))


@pytest.mark.parametrize("slope_deg", WALKED_SLOPES_DEG)
def test_the_controller_takes_the_ground_slope_from_the_scene(slope_deg):
    """`--set scene.slope_deg=...` alone sets the controller's ground slope: gamma = 3 deg - slope."""
    controller = runner.setup(load_scenario(SCENARIO, [f"scene.slope_deg={slope_deg}"])).controller
    assert controller.params["gait_slope_deg"] == TARGET_DEG and controller.params["ground_slope_deg"] == slope_deg
    assert controller.gamma_deg == TARGET_DEG - slope_deg
    mismatch = load_scenario(SCENARIO, [f"scene.slope_deg={slope_deg}", "controller.params.ground_slope_deg=1.0"])
    assert mismatch.controller_params["ground_slope_deg"] == 1.0  # set on purpose, it wins


@pytest.mark.parametrize("slope_deg", WALKED_SLOPES_DEG)
def test_on_a_slope_the_scenario_has_the_flat_hybrid_gait(slope_deg):
    """`bipedsim analyze` on a slope, nothing else set: the rigid fixed point, measured from the ground
    normal, and its period are flat ground's (Newton starts from the scenario's initial state, in the
    ground's frame, mapped back through the reset)."""
    flat = analysis(SCENARIO, "hybrid")
    tilted = runner.analyze(load_scenario(SCENARIO, [f"scene.slope_deg={slope_deg}"]), "hybrid")
    difference = np.abs(from_ground_normal(tilted.setup, tilted.fixed_point.x) - flat.fixed_point.x).max()
    print(f"slope {slope_deg:+.0f} deg: hybrid fixed point from the ground normal within {difference:.1e} of flat "
          f"ground's, period {tilted.period - flat.period:+.1e} s")
    assert difference < 1e-9 and abs(tilted.period - flat.period) < 1e-9
    assert tilted.violations == []


@pytest.fixture(scope="module")
def flat_walk() -> runner.RunReport:
    return runner.run(load_scenario(SCENARIO), MUJOCO_STEPS)


@pytest.mark.parametrize("slope_deg", WALKED_SLOPES_DEG)
def test_on_a_slope_the_scenario_walks_the_flat_mujoco_gait(flat_walk, slope_deg):
    """`bipedsim run` on a slope, nothing else set: MuJoCo walks, and after MUJOCO_STEPS steps from the
    same initial state (measured from the ground normal) the pre-impact state, measured so too, is flat
    ground's to within 5e-3 rad and 0.05 rad/s. Walking up 2 deg, where the rigid gait's ankle moment
    comes within 0.9 N m of the foot's bound, MuJoCo's stance foot rocks on its rolling friction early in
    each step: measured at -2 deg, 2.3e-3 rad and 1.4e-2 rad/s at step 40, 3.0e-3 and 1.6e-2 at steps 60
    and 100 (a settled offset, not a transient). Which of the nearby patterns of lift-off ticks the
    walk settles on depends on rounding: one build of the same code gave 7.1e-4 at step 40 (4 deg:
    1.6e-4 rad and 2.7e-3 rad/s)."""
    report = runner.run(load_scenario(SCENARIO, [f"scene.slope_deg={slope_deg}"]), MUJOCO_STEPS)
    assert not report.result.fell, report.result.fall_reason
    assert len(report.result.steps) == MUJOCO_STEPS
    tilted = from_ground_normal(report.setup, report.result.steps[-1].pre_impact)
    flat = flat_walk.result.steps[-1].pre_impact
    angles, rates = np.abs(tilted - flat)[:2], np.abs(tilted - flat)[2:]
    print(f"slope {slope_deg:+.0f} deg, step {MUJOCO_STEPS}: from the ground normal, angles within "
          f"{angles.max():.1e} rad and rates within {rates.max():.1e} rad/s of flat ground's")
    assert angles.max() < 5e-3 and rates.max() < 0.05
