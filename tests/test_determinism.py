"""A run is a function of its scenario: the same scenario gives bit-identical step records, in one
process and across processes; and a MuJoCo warning ends a run as a fall that quotes MuJoCo's text."""

import json
import subprocess
import sys

import pytest

from bipedsim import runner
from bipedsim.cli import main
from bipedsim.scenario import available_scenarios, load_scenario


@pytest.mark.parametrize("name", available_scenarios())
def test_the_same_scenario_gives_the_same_step_records(name):
    scenario = load_scenario(name)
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
