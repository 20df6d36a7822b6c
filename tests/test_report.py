"""`bipedsim report` and `bipedsim compare`: the figures exist, run files are walked again and checked."""

import json

from bipedsim.cli import main

FIGURES = ("phase_portraits.png", "eigenvalues.png", "convergence.png", "contact_forces.png", "torque_use.png")


def test_report_of_a_run_file_draws_every_figure(tmp_path, capsys):
    run = tmp_path / "run.json"
    assert main(["run", "compass-passive-slope", "--steps", "12", "--json", str(run), "--quiet"]) == 0
    assert main(["report", str(run), "--out", str(tmp_path / "report"), "--quiet"]) == 0
    for name in FIGURES:
        assert (tmp_path / "report" / name).stat().st_size > 10_000, name
    assert "12 steps; fixed point and eigenvalues on the mujoco engine" in capsys.readouterr().out


def test_report_refuses_a_run_file_that_its_scenario_does_not_reproduce(tmp_path, capsys):
    run = tmp_path / "run.json"
    assert main(["run", "compass-passive-slope", "--steps", "3", "--json", str(run), "--quiet"]) == 0
    summary = json.loads(run.read_text())
    summary["steps"][1]["pre_impact"]["theta_stance"] += 1e-9
    run.write_text(json.dumps(summary))
    assert main(["report", str(run), "--out", str(tmp_path / "report"), "--quiet"]) == 2
    assert "differ from a new run" in capsys.readouterr().err


def test_report_of_a_file_that_is_not_a_run_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"scenario": "compass-passive-slope"}')
    assert main(["report", str(bad), "--out", str(tmp_path / "r")]) == 2
    assert "bad.json: expected the JSON of `bipedsim run --json`" in capsys.readouterr().err


def test_compare_two_engines_side_by_side(tmp_path, capsys):
    figure = tmp_path / "compare.png"
    assert main(["compare", "compass-passive-slope", "compass-passive-slope", "--engine-b", "hybrid",
                 "--steps", "20", "--out", str(figure), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "compass-passive-slope (mujoco)" in out and "compass-passive-slope (hybrid)" in out
    difference = next(line for line in out.splitlines() if "B - A, last pre-impact" in line)
    # MuJoCo's soft impact against the rigid one: 2 % in the swing rate (models/compass/README.md), not 0.
    swing_rate = float(difference.split("dtheta_swing")[1].split()[0])
    assert 1e-3 < abs(swing_rate) < 0.05
    assert figure.stat().st_size > 10_000


def test_compare_robots_with_different_sections_exits_2(tmp_path, capsys):
    assert main(["compare", "compass-passive-slope", "compass3d-divider", "--steps", "2",
                 "--out", str(tmp_path / "c.png"), "--quiet"]) == 2
    assert "different section coordinates" in capsys.readouterr().err


def test_a_run_file_keeps_its_own_overrides(tmp_path, capsys):
    run = tmp_path / "run.json"
    assert main(["run", "compass-passive-slope", "--steps", "2", "--json", str(run), "--quiet"]) == 0
    assert main(["report", str(run), "--set", "scene.slope_deg=2", "--out", str(tmp_path / "r")]) == 2
    assert "is a run file, walked again with its own overrides" in capsys.readouterr().err
