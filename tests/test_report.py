"""`bipedsim report`, `bipedsim compare` and `bipedsim phase`: the figures exist, run files are walked again and checked."""

import json

import numpy as np
import pinocchio as pin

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


def test_the_sagittal_leg_angles_are_the_compass_leg_angles_and_their_rates_their_derivatives():
    """On the planar compass the sagittal angles of `phase` are its section's leg angles; on the 3D
    compass their rates are the time derivatives of the angles along a motion."""
    from bipedsim.io.figures import sagittal_leg_angles
    from bipedsim.model.robot import load_robot

    compass = load_robot("compass")
    x = np.array([0.2, -0.25, -1.1, 0.4])
    q, v = compass.state_from_section(x)
    np.testing.assert_allclose(sagittal_leg_angles(compass, q, v), x, atol=1e-12)
    robot = load_robot("compass3d")
    q, v = robot.state_from_section(np.array([0.05, 0.2, -0.25, 0.3, -1.1, 0.4]))
    h = 1e-6
    ahead, behind = (sagittal_leg_angles(robot, pin.integrate(robot.model, q, s * h * v), v) for s in (1, -1))
    np.testing.assert_allclose((ahead[:2] - behind[:2]) / (2 * h), sagittal_leg_angles(robot, q, v)[2:], atol=1e-6)


def test_phase_overlays_a_2d_gait_and_its_3d_reduction_from_both_engines(tmp_path, capsys):
    figure = tmp_path / "phase.png"
    assert main(["phase", "compass-symmetry-flat", "compass3d-routhian-flat", "--steps", "8", "--tail", "3",
                 "--out", str(figure), "--quiet"]) == 0
    out = capsys.readouterr().out
    for walk in ("compass-symmetry-flat (hybrid)", "compass-symmetry-flat (mujoco)",
                 "compass3d-routhian-flat (hybrid)", "compass3d-routhian-flat (mujoco)"):
        assert f"{walk}" in out and "8 steps, walked" in out.split(walk)[1].splitlines()[0]
    assert figure.stat().st_size > 10_000
