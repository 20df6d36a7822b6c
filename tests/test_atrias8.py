"""The 8-DOF ATRIAS-like biped (models/atrias8) under the SHS controller (controllers/shs.py) on the
hybrid engine, with the real impact. The MuJoCo scenario is not in scenarios/ yet: it does not walk
300 steps (models/atrias8/README.md)."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from bipedsim import runner
from bipedsim.scenario import load_scenario
from controllers.base import ControlInput

SCENARIO = Path(__file__).parent / "fixtures" / "atrias8-shs.toml"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(str(SCENARIO))


def test_the_model_has_atrias_mass_and_com_height(scenario):
    """61.6 kg (../shared/REFERENCE.md sec. 5) with the COM about 1 m up when the legs are straight."""
    model = runner.setup(scenario).robot.mj_model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert model.body_mass.sum() == pytest.approx(61.61, abs=0.01)
    assert data.subtree_com[0][2] == pytest.approx(1.0, abs=0.01)


def test_input_output_linearization_imposes_the_output_dynamics(scenario):
    """Eq. 52: with the controller's torques the stance-constrained dynamics give every output the
    acceleration the controller asked for."""
    built = runner.setup(scenario)
    q, v, _ = built.initial_state()
    controller, dynamics = built.controller, built.controller.dynamics
    u = controller.torques(ControlInput(0.0, q, v, "left", 0, 0.0))
    a, _ = dynamics.constrained_acceleration(q, v, built.robot.B @ u, controller.constraints)
    y, dy, J, drift = controller.outputs(q, v)
    p = controller.params
    w, k = p["omega"], p["k"]
    target = -w**2 * y - 2 * w * dy
    target[3:5] = -k * dy[3:5] - 2 * w * (dy[3:5] + k * y[3:5])
    np.testing.assert_allclose(J @ a + drift, target, atol=1e-8)


def test_the_hybrid_gait_is_stable_and_admissible(scenario):
    """With the torso leaning 0.15 rad forward and the rigid impact the hybrid model has an isolated,
    exponentially stable limit cycle (the asymmetries of sec. 4 turn the SHS's neutral energy stable)."""
    analysis = runner.analyze(scenario, "hybrid")
    magnitudes = np.abs(analysis.fixed_point.eigenvalues)
    print(f"period {analysis.period:.4f} s, |eigenvalues| {np.round(magnitudes[:6], 4)}")
    assert analysis.fixed_point.max_abs_eigenvalue < 1 and analysis.violations == []
    assert magnitudes[0] > 0.5  # the slow modes of the zero dynamics; the outputs' modes are fast
