"""Theorem 15 on a five-link gait file: the restricted map's eigenvalues (stance-leg chart) beside the
full-state map's nonzero ones, with the deadbeat correction on, at two integration tolerances.

    .venv/bin/python scripts/theorem15.py [GAIT.json] [--tolerances 1e-11 1e-12]

The slow test `tests/test_hzd_gait.py::test_the_restricted_map_in_the_stance_leg_chart_has_the_full_
maps_nonzero_eigenvalues` checks them on models/five_link/gaits/eq70.json; this runs the same
computation on any gait file, e.g. the one `bipedsim optimize fivelink-hzd-unstable --out FILE`
writes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bipedsim.analysis.poincare import find_fixed_point
from bipedsim.analysis.zero_dynamics import RestrictedMap
from bipedsim.engines.hybrid import HybridModel
from bipedsim.io.gait_file import read_gait
from bipedsim.model.robot import load_robot
from bipedsim.model.terrain import Ground
from controllers.hzd import HZDController

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", nargs="?", default=str(ROOT / "models/five_link/gaits/eq70.json"))
    parser.add_argument("--tolerances", type=float, nargs="+", default=[1e-11, 1e-12],
                        help="integration tolerances of the hybrid model")
    args = parser.parse_args()
    robot = load_robot("five_link")
    gait = read_gait(Path(args.gait))
    x = np.array([gait.x_minus[n] for n in robot.section_names])
    controller = HZDController(robot, {**gait.params, "deadbeat_fraction": 0.5})
    for tolerance in args.tolerances:
        model = HybridModel(robot, Ground(0.0, 1.0), controller, min_hip_height=0.3, max_step_duration=1.5,
                            tolerance=tolerance)
        rho = RestrictedMap(model, controller, x, chart=["stance_leg_angle", "stance_leg_roll"])
        restricted = find_fixed_point(rho, rho.coordinates(x), step=1e-6)
        full = find_fixed_point(model.return_map, x, step=1e-6, neutral=robot.neutral_section_index)
        print(f"tolerance {tolerance:g}")
        print(f"  restricted map  {np.array2string(restricted.eigenvalues, precision=5)}")
        print(f"  full state      {np.array2string(full.eigenvalues[:rho.dimension + 1], precision=5)}")


if __name__ == "__main__":
    main()
