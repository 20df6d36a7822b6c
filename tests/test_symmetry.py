"""Controlled symmetries (Spong & Bullo 2005; tutorial sec. 6.3) on the compass with ankles: on any
slope the controlled walker moves as the passive one on the slope it is made to feel."""

import math

import numpy as np
import pytest

from bipedsim.analysis.poincare import find_fixed_point
from bipedsim.engines.hybrid import HybridModel
from bipedsim.engines.mujoco import Simulation
from bipedsim.model.robot import load_robot
from bipedsim.model.terrain import Ground
from controllers import CONTROLLERS

TARGET_DEG = 3.0  # the passive gait every controlled walker is made to walk
SLOPES_DEG = [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0, 4.0]
GUESS = np.array([-0.3237, 0.2190, -1.5012, -1.8008])  # near the passive 3 deg fixed point


def rotation(slope_deg: float) -> np.ndarray:
    """Add to section coordinates to express leg angles from the ground normal instead of the vertical."""
    return np.array([math.radians(slope_deg)] * 2 + [0.0, 0.0])


def controlled(slope_deg: float, friction: float = 1.0) -> tuple:
    robot = load_robot("compass_ankle")
    controller = CONTROLLERS["symmetry"](robot, {"slope_deg": TARGET_DEG - slope_deg, "damped_joints": ["ankle_right"]})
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
