"""HZD gaits of the five-link biped built from their pre-impact state (bipedsim.analysis.hzd_gait):
the Bézier end coefficients put both ends of the step on the zero dynamics manifold, and the gait
search (scripts/five_link_gait.py) finds an admissible periodic gait from a cold start."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bipedsim.analysis.hzd_gait import GaitBuilder
from bipedsim.engines.hybrid import HybridModel
from bipedsim.model.robot import load_robot
from bipedsim.model.terrain import Ground
from controllers import CONTROLLERS
from controllers.base import ControlInput

ROOT = Path(__file__).resolve().parents[1]
OUTPUTS = ["knee_left", "hip_roll_left", "hip_pitch_left", "hip_roll_right", "hip_pitch_right", "knee_right"]
"""Tutorial eq. 70: the six actuated joints."""


def test_both_ends_of_the_step_lie_on_the_zero_dynamics_manifold():
    """Any pre-impact state (here straight legs at +-0.16 rad, the stance leg turning at 1.27 rad/s,
    the torso rolling at 0.4 rad/s): y and dy/dt vanish there and after the impact, and the deadbeat
    correction has nothing to correct."""
    robot = load_robot("five_link")
    model = HybridModel(robot, Ground(0.0, 1.0), CONTROLLERS["passive"](robot, {}))
    builder = GaitBuilder(model, OUTPUTS, "stance_leg_angle", degree=4, settings={"deadbeat_fraction": 0.5})
    x = np.array([0, 0, 0, 0.16, 0, 0, -0.16, 0, 0.4, 0, 0, 1.27, 0, 0, -1.27, 0.0])
    controller = builder.controller(x, np.array([[0.0], [0.0], [0.0], [0.0], [0.0], [0.6]]))
    q, v, q_plus, v_plus = builder.post_impact(x)
    for state in ((q, v), (q_plus, v_plus)):
        y, dy, _, _ = controller.outputs(*state)
        assert np.abs(y).max() < 1e-12 and np.abs(dy).max() < 1e-12
    controller.on_footstrike(ControlInput(0.0, q_plus, v_plus, "left", 0, 0.0, model.first_domain))
    assert np.abs(controller._correction).max() < 1e-12


@pytest.mark.slow
def test_an_admissible_periodic_gait_from_a_cold_start(tmp_path):
    """From the script's cold start: a gait at 0.41 m/s (the paper's 0.75 leg lengths per second) that
    repeats its pre-impact state, with every admissibility margin non-negative (normal force and
    impulse, friction, lift-off, clearance of 1 cm, 20 N m)."""
    out = tmp_path / "gait.json"
    done = subprocess.run([sys.executable, str(ROOT / "scripts/five_link_gait.py"), "--json", str(out)],
                          capture_output=True, text=True, cwd=ROOT, timeout=3000)
    assert done.returncode == 0, done.stderr
    gait = json.loads(out.read_text())
    assert gait["admissible"], gait["message"]
    assert gait["speed_mps"] == pytest.approx(0.41, rel=1e-6)
    assert gait["periodicity"] < 1e-6
    assert min(gait["margins"].values()) > -1e-6, gait["margins"]
