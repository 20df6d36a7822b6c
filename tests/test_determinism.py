"""A run is a function of its scenario: the same scenario (and seed) gives bit-identical step records,
in one process and across processes, calm or disturbed; and a MuJoCo warning ends a run as a fall that quotes MuJoCo's text."""

import json
import subprocess
import sys

import pytest

from bipedsim import runner
from bipedsim.cli import main
from bipedsim.scenario import available_scenarios, load_scenario


DISTURBED = {
    "calm": [],
    "noise": ["disturbances.sensors.angle_noise_rad=0.001", "disturbances.sensors.rate_noise_radps=0.01",
              "disturbances.sensors.position_noise_m=0.0005", "disturbances.sensors.velocity_noise_mps=0.005",
              "disturbances.sensors.seed=7"],
    "rough": ["disturbances.terrain.rms_m=0.0005", "disturbances.terrain.start_m=0.4",
              "disturbances.terrain.length_m=3", "disturbances.terrain.seed=7"],
}
"""Scenario overrides under which every scenario must repeat itself exactly."""


@pytest.mark.parametrize("disturbed", DISTURBED)
@pytest.mark.parametrize("name", available_scenarios())
def test_the_same_scenario_gives_the_same_step_records(name, disturbed):
    scenario = load_scenario(name, DISTURBED[disturbed])
    first, second = (runner.run(scenario, 3).summary()["steps"] for _ in range(2))
    assert len(first) == 3 and first == second  # exact: floats compared bit for bit


def test_two_processes_write_the_same_step_records(tmp_path):
    records = []
    for i in range(2):
        out = tmp_path / f"run{i}.json"
        done = subprocess.run([sys.executable, "-m", "bipedsim.cli", "run", "compass-symmetry-flat", "--steps", "3",
                               "--json", str(out)], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        records.append(json.loads(out.read_text())["steps"])
    assert records[0] == records[1]


def test_a_mujoco_warning_ends_the_run_with_its_text(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo also logs the warning to MUJOCO_LOG.TXT in the working directory
    out = tmp_path / "unstable.json"
    status = main(["run", "compass-passive-slope", "--set", "initial_state.coordinates.dtheta_swing=1e11",
                   "--steps", "3", "--json", str(out), "--quiet"])
    summary = json.loads(out.read_text())
    assert status == 1 and summary["fell"]
    assert "MuJoCo warning mjWARN_BADQVEL: Nan, Inf or huge value in QVEL" in summary["fall_reason"]
