"""A run's rerun recording exists and reads back with rerun's own tooling."""

import shutil
import subprocess
import sys
from pathlib import Path

from bipedsim.cli import main

RERUN = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
EXPECTED_ENTITIES = ["/world/floor", "/world/robot/leg_left/foot_left_collision", "/joints/theta_left",
                     "/torques/hip", "/contact/right/foot/normal_force", "/events/footstrike"]


def test_recording_reads_back(tmp_path):
    path = tmp_path / "run.rrd"
    assert main(["run", "compass-passive-slope", "--steps", "3", "--record", str(path)]) == 0
    assert path.stat().st_size > 0
    verify = subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True, text=True)
    assert verify.returncode == 0, verify.stderr
    printed = subprocess.run([RERUN, "rrd", "print", str(path)], capture_output=True, text=True)
    assert printed.returncode == 0, printed.stderr
    for entity in EXPECTED_ENTITIES:
        assert entity in printed.stdout, f"{entity} missing from the recording"
