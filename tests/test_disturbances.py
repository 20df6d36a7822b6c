"""Pushes act in their step only, and `stress` finds what a walker survives."""

import json

import numpy as np

from bipedsim import runner
from bipedsim.cli import main
from bipedsim.scenario import load_scenario


def _pre_impacts(overrides: list[str], steps: int) -> np.ndarray:
    return np.array([r.pre_impact for r in runner.run(load_scenario("compass3d-divider", overrides), steps).result.steps])


def test_a_push_changes_the_walk_from_its_step_on_and_by_its_direction():
    steps = 8
    calm = _pre_impacts([], steps)
    push = ["disturbances.push.impulse_Ns=10", "disturbances.push.step=4"]
    forward = _pre_impacts(push, steps)
    lateral = _pre_impacts(push + ["disturbances.push.direction_deg=90"], steps)
    assert np.array_equal(calm[:4], forward[:4])  # steps 0-3 end before the push acts in step 4
    assert np.abs(forward[4] - calm[4]).max() > 1e-3 and np.abs(lateral[4] - calm[4]).max() > 1e-3
    assert np.abs(forward[4] - lateral[4]).max() > 1e-3


def test_a_torso_push_on_a_robot_without_a_torso_is_an_input_error(capsys):
    assert main(["run", "compass3d-divider", "--set", "disturbances.push.impulse_Ns=1",
                 "--set", "disturbances.push.target=torso"]) == 2
    assert "key 'disturbances.push.target': robot 'compass3d_divider' has no torso site" in capsys.readouterr().err


def test_stress_bisects_between_the_last_survived_and_the_first_failed_push(tmp_path, capsys):
    out = tmp_path / "stress.json"
    assert main(["stress", "compass3d-divider", "push_backward", "--values", "2", "400", "--steps", "40",
                 "--set", "disturbances.push.step=6", "--bisections", "2", "--workers", "1", "--json", str(out),
                 "--quiet"]) == 0
    result = json.loads(out.read_text())
    small, large = result["rows"]
    assert small["survived"] and small["reconverged_after_steps"] is not None and not large["survived"]
    assert [r["value"] for r in result["bisection"]][0] == 201.0
    assert small["value"] <= result["largest_survived"] < result["first_failed"] <= 400
    assert "largest survived" in capsys.readouterr().out


def test_stress_refuses_a_push_that_is_not_positive(capsys):
    assert main(["stress", "compass3d-divider", "push_lateral", "--values", "0"]) == 2
    assert "expected positive impulses" in capsys.readouterr().err
