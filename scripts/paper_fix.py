"""The tutorial's fix for an unstable five-link HZD gait (sec. 5.5) applied to a gait file: the swing
hip's roll output replaced by the frontal distance from the swing foot to the centre of mass, its
Bézier fitted along the gait's step (`bipedsim.analysis.hzd_gait.refit_output`), and the closed loop's
Poincaré eigenvalues under both outputs on the hybrid engine (restricted map in the stance leg's
chart, full state; deadbeat correction on).

    .venv/bin/python scripts/paper_fix.py [GAIT.json] [--json FILE]

It also prints what the linear inverted pendulum predicts for a foot placed at a fixed lateral offset
from the centre of mass at every footstrike, the fix's idealisation: the lateral map's eigenvalue is
-cosh(omega T), omega = sqrt(g / COM height), T the step period (unstable for any T > 0).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from bipedsim.analysis.hzd_gait import GaitBuilder, refit_output, walk_gait_step
from bipedsim.analysis.poincare import find_fixed_point
from bipedsim.analysis.zero_dynamics import RestrictedMap
from bipedsim.engines.hybrid import HybridModel
from bipedsim.io.gait_file import read_gait
from bipedsim.model.robot import load_robot
from bipedsim.model.terrain import Ground
from controllers.hzd import HZDController

ROOT = Path(__file__).resolve().parents[1]
CHART = ["stance_leg_angle", "stance_leg_roll"]


def eigenvalues(robot, params: dict, x: np.ndarray) -> dict:
    """The closed loop's fixed point near x: full-state and restricted eigenvalue magnitudes, seconds."""
    model = HybridModel(robot, Ground(0.0, 1.0), HZDController(robot, params), min_hip_height=0.3,
                        max_step_duration=1.5)
    start = time.perf_counter()
    full = find_fixed_point(model.return_map, x, step=1e-6, neutral=robot.neutral_section_index)
    rho = RestrictedMap(model, model.controller, full.x, CHART)
    restricted = find_fixed_point(rho, rho.coordinates(full.x), step=1e-6)
    return {"full": sorted(np.abs(full.eigenvalues).tolist(), reverse=True)[:4],
            "restricted": sorted(np.abs(restricted.eigenvalues).tolist(), reverse=True),
            "moved": float(np.abs(full.x - x).max()), "seconds": time.perf_counter() - start, "x": full.x}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("gait", nargs="?", default=str(ROOT / "models/five_link/gaits/eq70.json"))
    parser.add_argument("--json", metavar="FILE", help="write the eigenvalues and the LIP estimate as JSON")
    args = parser.parse_args()
    gait = read_gait(args.gait)
    robot = load_robot(gait.robot)
    x = np.array([gait.x_minus[n] for n in robot.section_names])
    params = dict(gait.params)
    own = eigenvalues(robot, params, x)
    print(f"{args.gait}: outputs {', '.join(params['outputs'])}")
    print(f"  |eigenvalues| restricted {np.round(own['restricted'], 4).tolist()}, full {np.round(own['full'], 4).tolist()} "
          f"({own['seconds']:.1f} s)")

    model = HybridModel(robot, Ground(0.0, 1.0), HZDController(robot, params), tolerance=1e-9,
                        min_hip_height=0.3, max_step_duration=1.5)
    builder = GaitBuilder(model, params["outputs"], params["phase_function"], len(params["bezier"][0]) - 1)
    interior = np.array(params["bezier"])[:, 2:-2]
    step = walk_gait_step(builder, own["x"], interior if interior.size else None).step
    fixed = refit_output(robot, params, step, "hip_roll_right", "swing_foot_com_frontal")
    fix = eigenvalues(robot, fixed, own["x"])
    print(f"with swing_foot_com_frontal for the swing hip's roll (the fixed point moved {fix['moved']:.1e}):")
    print(f"  |eigenvalues| restricted {np.round(fix['restricted'], 4).tolist()}, full {np.round(fix['full'], 4).tolist()} "
          f"({fix['seconds']:.1f} s)")

    q, _ = model.state(own["x"])
    com_height = float(pin.centerOfMass(robot.model, robot.model.createData(), q)[2])
    omega = math.sqrt(9.81 / com_height)
    lip = math.cosh(omega * step.duration)
    print(f"linear inverted pendulum, foot at a fixed lateral offset from the COM: |lambda| = cosh(omega T) = "
          f"cosh({omega:.3f} 1/s x {step.duration:.4f} s) = {lip:.3f} (COM {com_height:.4f} m up at x-)")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "gait": args.gait, "outputs": {k: v for k, v in own.items() if k != "x"},
            "paper_fix": {k: v for k, v in fix.items() if k != "x"},
            "lip_cosh_omega_T": lip, "com_height_m": com_height, "period_s": step.duration}, indent=2) + "\n")


if __name__ == "__main__":
    main()
