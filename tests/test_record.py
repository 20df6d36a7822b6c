"""Recordings read back with rerun's own tooling and hold what the README's layout promises."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from bipedsim import runner
from bipedsim.cli import main
from bipedsim.io.samples import kinematics
from bipedsim.scenario import load_scenario

RERUN = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
RUN_ENTITIES = [
    "/world/ground", "/world/robot/leg_left/foot_left_collision", "/world/contact/right_foot", "/world/com",
    "/world/com_ground", "/world/swing_path", "/world/footprints",
    "/series/joint_angle/theta_left", "/series/joint_rate/theta_left", "/series/torque/hip/value",
    "/series/normal_force/right_foot", "/series/friction_use/right_foot", "/series/energy/total", "/series/domain",
    "/step/length_m", "/step/log10_distance", "/step/swing_clearance_m", "/events/footstrike",
]


def _printed(path: Path) -> str:
    verify = subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True, text=True)
    assert verify.returncode == 0, verify.stderr
    printed = subprocess.run([RERUN, "rrd", "print", str(path)], capture_output=True, text=True)
    assert printed.returncode == 0, printed.stderr
    return printed.stdout


def test_run_recording_has_the_layout_and_a_blueprint(tmp_path):
    path = tmp_path / "run.rrd"
    assert main(["run", "compass-passive-slope", "--steps", "3", "--record", str(path)]) == 0
    printed = _printed(path)
    for entity in RUN_ENTITIES:
        assert entity in printed, f"{entity} missing from the recording"
    assert "/view/" in printed and "/container/" in printed, "no blueprint in the recording"


def test_virtual_constraints_are_recorded_for_a_controller_that_has_them(tmp_path):
    path = tmp_path / "atrias.rrd"
    assert main(["run", "atrias8-shs", "--steps", "1", "--record", str(path), "--quiet"]) == 0
    printed = _printed(path)
    assert "/series/output/y0" in printed and "/series/output_rate/dy5" in printed


def test_analyze_records_the_orbit_and_the_eigenvalues(tmp_path):
    path = tmp_path / "gait.rrd"
    assert main(["analyze", "compass-passive-slope", "--engine", "both", "--record", str(path), "--quiet"]) == 0
    for engine in ("hybrid", "mujoco"):
        printed = _printed(tmp_path / f"gait-{engine}.rrd")
        for entity in ("/analysis/eigenvalues", "/analysis/unit_circle", "/world/robot/leg_left", "/series/joint_angle/theta_left"):
            assert entity in printed, f"{entity} missing from the {engine} recording"


def test_sampled_energy_is_the_dynamics_energy():
    """The recording's energies (MuJoCo's, from the sampled states) are Pinocchio's at the same states."""
    report = runner.run(load_scenario("compass-passive-slope"), 2, record_every=50)
    sim = report.setup.simulation()
    samples = report.result.trajectory.arrays()
    kin = kinematics(sim.model, sim.ids.site, samples["qpos"], samples["qvel"])
    robot = sim.robot
    expected = [sim.dynamics.energy(robot.q_from_mujoco(qpos), robot.v_from_mujoco(qpos, qvel))
                for qpos, qvel in zip(samples["qpos"], samples["qvel"])]
    assert len(expected) > 10
    assert np.allclose(kin.kinetic + kin.potential, expected, atol=1e-9 * max(map(abs, expected)))


def test_unwritable_recording_exits_2_before_running(capsys):
    assert main(["run", "compass-passive-slope", "--steps", "1", "--record", "/proc/forbidden.rrd"]) == 2
    assert "--record" in capsys.readouterr().err


BOLT_WITHOUT_TORQUES = """
description = "ODRI Bolt without torques: it falls"
robot = "bolt"
steps = 5

[controller]
type = "passive"

[initial_state]
coordinates = { roll = 0.0, pitch = 0.0, haa_stance = 0.0, hfe_stance = 0.3, kfe_stance = -0.6, haa_swing = 0.0, hfe_swing = 0.5, kfe_swing = -1.0, droll = 0.0, dpitch = 0.0, dhaa_stance = 0.0, dhfe_stance = 0.0, dkfe_stance = 0.0, dhaa_swing = 0.0, dhfe_swing = 0.0, dkfe_swing = 0.0 }

[stop]
min_hip_height_m = 0.15
"""


def test_a_fall_is_recorded_with_its_reason_and_the_urdf_meshes(tmp_path):
    """Bolt's meshes come from example-robot-data's URDF; the run falls and the recording says why."""
    scenario = tmp_path / "bolt-falls.toml"
    scenario.write_text(BOLT_WITHOUT_TORQUES)
    path = tmp_path / "bolt.rrd"
    assert main(["run", str(scenario), "--record", str(path), "--quiet"]) == 1
    printed = _printed(path)
    assert "/events/fall" in printed and "Mesh3D" in printed
    assert "/world/robot/FL_LOWER_LEG" in printed


def test_a_run_on_a_terrain_records_its_boxes_and_heightfield_instead_of_the_plane(tmp_path):
    path = tmp_path / "rough.rrd"
    assert main(["run", "compass3d-divider", "--steps", "2", "--record", str(path), "--quiet",
                 "--set", "disturbances.terrain.rms_m=0.001", "--set", "disturbances.terrain.length_m=2",
                 "--set", "disturbances.terrain.step_height_m=-0.01", "--set", "disturbances.terrain.step_distance_m=4"]) in (0, 1)
    printed = _printed(path)
    for entity in ("/world/ground/terrain_flat0", "/world/ground/terrain_rough", "/world/ground/terrain_flat2"):
        assert entity in printed, f"{entity} missing from the recording"
    assert "Mesh3D" in printed and "/world/ground - " not in printed  # not the plane
