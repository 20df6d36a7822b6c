"""Newton's method from the scenario's own state on the section (no walk that must stay up), unstable
orbits found as well as stable ones, and continuation of the compass gait along the slope through its
period-doubling bifurcation (tutorial sec. 3; Goswami et al. 1998)."""

import json

import numpy as np
import pytest

from bipedsim import runner
from bipedsim.cli import main
from bipedsim.scenario import load_scenario


def test_newton_starts_from_the_initial_state_mapped_back_through_the_reset():
    """compass-passive-slope starts post-impact: its seed is the preimage of that state under the rigid
    footstrike, and Delta(seed) gives the initial state back."""
    built = runner.setup(load_scenario("compass-passive-slope"))
    seed, how = runner._section_seed(built, "hybrid")
    assert "inverse of the footstrike's reset" in how
    q, v, _ = built.initial_state()
    np.testing.assert_allclose(built.hybrid().post_impact(seed), built.robot.section_coordinates(q, v), atol=1e-10)


def test_a_start_whose_reset_cannot_be_inverted_walks_to_the_section():
    """atrias8-shs's designed start (a LIP start, no impact's image) is carried along the flow instead."""
    built = runner.setup(load_scenario("atrias8-shs"))
    assert runner._section_seed(built, "hybrid")[1] == "walked 1 step from the initial state"


@pytest.mark.parametrize("slope_deg", [3.5, 5.0])
def test_analyze_finds_the_orbit_where_a_warm_up_walk_fell(slope_deg):
    """The issue's case: 20 warm-up steps from the scenario's state fell at 3.5 and 5 degrees. Newton
    from the scenario's own state finds the period-one orbit at both, stable at 3.5, unstable at 5
    (past the period doubling), and it is a fixed point of the map."""
    scenario = load_scenario("compass-passive-slope", [f"scene.slope_deg={slope_deg}"])
    result = runner.analyze(scenario, "hybrid")
    fp = result.fixed_point
    model = result.setup.hybrid()
    assert np.abs(model.return_map(fp.x) - fp.x).max() < 1e-9
    assert (fp.max_abs_eigenvalue < 1) == (slope_deg == 3.5)
    assert not result.violations


def test_warm_up_steps_are_a_scenario_key():
    """With analysis.warmup_steps the seed is the walk's last section state; the fixed point is the same."""
    cold = runner.analyze(load_scenario("compass-passive-slope"), "hybrid")
    warm = runner.analyze(load_scenario("compass-passive-slope", ["analysis.warmup_steps=20"]), "hybrid")
    assert warm.seeded_by == "walked 20 steps from the initial state"
    np.testing.assert_allclose(warm.fixed_point.x, cold.fixed_point.x, atol=1e-8)


def test_continuation_shows_the_compass_losing_stability_by_period_doubling(tmp_path, capsys):
    out = tmp_path / "branch.json"
    assert main(["analyze", "compass-passive-slope", "--continue", "scene.slope_deg", "3", "5", "9",
                 "--json", str(out), "--quiet"]) == 0
    branch = json.loads(out.read_text())
    rows = branch["rows"]
    assert [r["value"] for r in rows] == pytest.approx(np.linspace(3, 5, 9))
    assert rows[0]["stable"] and not rows[-1]["stable"]
    # Along the branch the step gets longer and faster (the stance angle at the footstrike grows).
    stance = [r["fixed_point"]["theta_stance"] for r in rows]
    assert all(b < a for a, b in zip(stance, stance[1:]))
    [bifurcation] = branch["bifurcations"]
    assert bifurcation["change"] == "loses stability" and bifurcation["kind"].startswith("period doubling")
    lo, hi = bifurcation["between"]
    below = next(r for r in rows if r["value"] == lo)
    above = next(r for r in rows if r["value"] == hi)
    # The eigenvalue that leaves is real and negative, inside on one side of -1 and outside on the other.
    assert below["eigenvalues"][0][1] == 0 and -1 < below["eigenvalues"][0][0] < -0.5
    assert above["eigenvalues"][0][1] == 0 and above["eigenvalues"][0][0] < -1
    assert "period doubling (an eigenvalue through -1)" in capsys.readouterr().out


@pytest.mark.parametrize("arguments, message", [
    (["scene.slope_deg", "3", "5", "1"], "N >= 2"),
    (["scene.slope_deg", "3", "five", "4"], "expected KEY FROM TO N"),
    (["scene.slope", "3", "5", "4"], "key 'scene.slope': unknown key"),
])
def test_bad_continuation_arguments_exit_2_naming_what_was_expected(arguments, message, capsys):
    assert main(["analyze", "compass-passive-slope", "--continue", *arguments]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("engine", ["hybrid", "mujoco"])
def test_an_analysis_in_worker_processes_is_the_serial_one(engine):
    """`analyze --workers 2` runs the Jacobians' return maps in forked workers: the same fixed point
    and Jacobian bit for bit (each map starts from its own state, on MuJoCo from reset data), and the
    same count of maps reported as progress."""
    scenario = load_scenario("compass-passive-slope")
    ticks = {1: [], 2: []}
    serial, forked = (runner.analyze(scenario, engine, progress=lambda w=workers: ticks[w].append(1), workers=workers)
                      for workers in (1, 2))
    assert np.array_equal(serial.fixed_point.x, forked.fixed_point.x)
    assert np.array_equal(serial.fixed_point.jacobian, forked.fixed_point.jacobian)
    assert len(ticks[1]) == len(ticks[2]) > 2 * len(serial.fixed_point.x)
