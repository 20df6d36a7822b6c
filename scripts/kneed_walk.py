"""The kneed biped's sagittal model (models/kneed) on the hybrid engine, walked from the published
knee-lock state (models/kneed/paper.toml) under the paper's controller: per step its state at the
next knee lock in the paper's coordinates, its period, each domain's duration, the swing foot's
clearance and the admissibility checks that failed, until it falls.

    .venv/bin/python scripts/kneed_walk.py [--steps N] [--mass-scale S] [--toe M]

--mass-scale multiplies every mass of the model (the gait without control does not change; the
controller's gains weigh less), --toe moves the toe point (m ahead of the ankle, 0.15 in the model):
both walk a temporary copy of models/kneed, for the interpretations README.md compares.
"""

from __future__ import annotations

import argparse
import re
import shutil
import tempfile
import tomllib
from pathlib import Path

import numpy as np

from bipedsim.engines.hybrid import WALKING_TOLERANCE, HybridModel
from bipedsim.errors import Fall
from bipedsim.model.robot import Robot
from bipedsim.model.terrain import Ground
from controllers import CONTROLLERS

MODEL = Path(__file__).resolve().parents[1] / "models" / "kneed"
TOE_M = 0.15  # the model's toe, m ahead of the ankle


def variant(directory: Path, mass_scale: float, toe: float) -> Path:
    """A copy of models/kneed in `directory` with its masses scaled and its toe moved."""
    shutil.copytree(MODEL, directory)
    xml = (directory / "kneed.xml").read_text()
    xml = re.sub(r'mass="([0-9.]+)"', lambda m: f'mass="{float(m.group(1)) * mass_scale:g}"', xml)
    xml = re.sub(rf'pos="{TOE_M:g} 0 ', f'pos="{toe:g} 0 ', xml)
    (directory / "kneed.xml").write_text(xml)
    toml = (directory / "robot.toml").read_text()
    heel = 0.05
    (directory / "robot.toml").write_text(toml.replace(f"support = [{TOE_M + heel:g},", f"support = [{toe + heel:g},"))
    return directory


def paper_coordinates(names, x: np.ndarray) -> np.ndarray:
    """(q2, q4, q6, dq2, dq4, dq5, dq6) of the paper's knee-lock section from this model's coordinates."""
    c = dict(zip(names, x))
    return np.array([-c["theta_stance"], c["theta_swing"] - c["theta_stance"], c["ankle_swing"],
                     -c["dtheta_stance"], c["dtheta_swing"] - c["dtheta_stance"], c["dknee_swing"], c["dankle_swing"]])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--mass-scale", type=float, default=1.0)
    parser.add_argument("--toe", type=float, default=TOE_M, help="toe point, m ahead of the ankle")
    args = parser.parse_args()
    paper = tomllib.loads((MODEL / "paper.toml").read_text())
    with tempfile.TemporaryDirectory() as tmp:
        directory = MODEL if (args.mass_scale, args.toe) == (1.0, TOE_M) else \
            variant(Path(tmp) / "kneed", args.mass_scale, args.toe)
        robot = Robot(directory)
        controller = CONTROLLERS[paper["controller"]["type"]](robot, paper["controller"]["params"])
        model = HybridModel(robot, Ground(0.0, 1.0), controller, section="knee_free", tolerance=WALKING_TOLERANCE)
        names = robot.section_names
        x = np.array([paper["knee_lock"]["coordinates"][n] for n in names])
        print(f"masses x {args.mass_scale:g}, toe {args.toe:g} m; knee-lock states as (q2, q4, q6, dq2, dq4, dq5, dq6)")
        print(f"published  {np.array2string(paper_coordinates(names, x), precision=4, suppress_small=True)}")
        for k in range(args.steps):
            try:
                step = model.gait_step(x)
                x, period = model.section_to_section(x)
            except Fall as fall:
                print(f"step {k + 1}: fell: {fall}")
                return
            phases = ", ".join(f"{p.domain} {p.t_end - p.t_start:.3f}" for p in step.phases)
            failed = "; ".join(f"{v.quantity} in {v.domain}" for v in step.violations) or "none"
            print(f"step {k + 1}: {np.array2string(paper_coordinates(names, x), precision=4, suppress_small=True)}  "
                  f"period {period:.3f} s ({phases}); swing clearance {step.swing_clearance * 1000:.1f} mm; "
                  f"failed checks: {failed}")


if __name__ == "__main__":
    main()
