"""A periodic HZD gait of the five-link biped (models/five_link) from a cold start, and its Poincaré
eigenvalues on the hybrid engine: the state of issue #11's gait search.

    .venv/bin/python scripts/five_link_gait.py [--speed 0.41] [--optimize] [--frontal-output] [--json FILE]

Outputs of eq. 70 (the six actuated joints), theta the stance leg's sagittal angle (eq. 71), Bézier
degree 4 (the swing knee's bend at mid-step is the interior coefficient). `GaitOptimizer.admissible_gait`:
trust-region least squares on periodicity of the zero dynamics, the phase at the guard, the guard at
x-, the speed and the violated admissibility conditions (1 cm of swing-foot clearance, 20 N m); with
--optimize, `GaitOptimizer.solve`: then eq. 68 under every constraint from there. It prints the gait, its
admissibility margins (scaled as the optimiser's constraints) and the full-state eigenvalues of the
closed loop (deadbeat correction on): the restricted map's are its nonzero ones (Theorem 15); with
--frontal-output also those under the paper's fix (sec. 5.5).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from bipedsim.analysis.hzd_gait import GaitBuilder, GaitOptimizer, GaitProblem
from bipedsim.analysis.poincare import find_fixed_point
from bipedsim.dynamics.kinematics import FUNCTIONS, Kinematics, kinematic_function
from bipedsim.engines.hybrid import ANALYSIS_TOLERANCE, HybridModel
from bipedsim.model.robot import load_robot
from bipedsim.model.terrain import Ground
from controllers import CONTROLLERS
from controllers.bezier import Bezier
from controllers.hzd import HZDController

OUTPUTS = ["knee_left", "hip_roll_left", "hip_pitch_left", "hip_roll_right", "hip_pitch_right", "knee_right"]
SEARCH_TOLERANCE = 1e-7
"""Integration tolerance of the search's steps (the eigenvalues use ANALYSIS_TOLERANCE)."""


def cold_start(leg_angle: float = 0.16, speed: float = 0.7, roll_rate: float = 0.4) -> np.ndarray:
    """A guess with no gait behind it: straight legs at +-leg_angle, the stance leg turning at
    speed / leg length, the torso upright and rolling toward the swing side at roll_rate, the swing
    knee to bend by 0.6 rad at mid-step (the degree-4 interior coefficient)."""
    w = speed / 0.55
    x = np.array([0, 0, 0, leg_angle, 0, 0, -leg_angle, 0, roll_rate, 0, 0, w, 0, 0, -w, 0.0])
    interior = np.zeros(6)
    interior[5] = 0.6
    return np.concatenate([x, interior])


def closed_loop_eigenvalues(robot, ground: Ground, params: dict, x: np.ndarray):
    """(fixed point, seconds): the full-state return map's fixed point near x under the gait's HZD
    controller with the deadbeat correction on, at ANALYSIS_TOLERANCE."""
    model = HybridModel(robot, ground, HZDController(robot, {**params, "deadbeat_fraction": 0.5}),
                        tolerance=ANALYSIS_TOLERANCE, min_hip_height=0.3, max_step_duration=1.5)
    start = time.perf_counter()
    fp = find_fixed_point(model.return_map, x, step=1e-6, neutral=robot.neutral_section_index)
    return fp, time.perf_counter() - start


def frontal_output_params(robot, params: dict, gait) -> dict:
    """The paper's fix (sec. 5.5): the swing hip's roll output replaced by the frontal distance from
    the swing foot to the centre of mass, its Bézier d*(theta) fitted along the gait's step with the
    ends' values and slopes kept (least squares in between)."""
    kinematics, d = Kinematics(robot), kinematic_function(robot, "swing_foot_com_frontal", "outputs")
    theta = FUNCTIONS[params["phase_function"]](robot)
    span = params["theta_minus"] - params["theta_plus"]
    s, values, slopes = [], [], []
    for _, _, states in gait.step.flows:
        for y in states:
            kinematics.update(y[:robot.nq], y[robot.nq:])
            (th, g_th, _), (value, g_d, _) = theta(kinematics), d(kinematics)
            v = y[robot.nq:]
            s.append((th - params["theta_plus"]) / span)
            values.append(value)
            slopes.append((g_d @ v) / (g_th @ v) * span)
    degree = len(params["bezier"][0]) - 1
    fit = Bezier.fit(np.array(s), np.array(values), degree, end_slopes=(slopes[0], slopes[-1]))
    row = OUTPUTS.index("hip_roll_right")
    outputs, bezier = list(params["outputs"]), [list(b) for b in params["bezier"]]
    outputs[row], bezier[row] = "swing_foot_com_frontal", fit.alpha[0].tolist()
    return {**params, "outputs": outputs, "bezier": bezier}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--speed", type=float, default=0.41, help="target speed, m/s (paper: 0.75 leg lengths/s)")
    parser.add_argument("--optimize", action="store_true", help="minimise eq. 68 under every constraint after the search")
    parser.add_argument("--frontal-output", action="store_true",
                        help="also analyse the gait with the paper's fix: the swing foot's frontal distance from the COM "
                             "as the output instead of the swing hip's roll")
    parser.add_argument("--json", metavar="FILE", help="write the gait (x-, Bézier coefficients) and the numbers")
    args = parser.parse_args()
    robot = load_robot("five_link")
    ground = Ground(0.0, 1.0)
    model = HybridModel(robot, ground, CONTROLLERS["passive"](robot, {}), tolerance=SEARCH_TOLERANCE,
                        min_hip_height=0.3, max_step_duration=1.5)
    builder = GaitBuilder(model, OUTPUTS, "stance_leg_angle", degree=4, settings={"deadbeat_fraction": 0.0})
    z0 = cold_start()
    start = time.perf_counter()
    problem = GaitProblem(target_speed=args.speed, torque_limit=20.0, min_clearance=0.01)
    optimizer = GaitOptimizer(builder, problem, z0)
    report = lambda phase, i, cost, violation: print(
        f"  {phase} {i:3d}: {time.perf_counter() - start:6.1f} s, cost {cost:9.3f}, violation {violation:.1e}", flush=True)
    result = optimizer.solve(z0, max_iterations=80, progress=report) if args.optimize else \
        optimizer.admissible_gait(z0, progress=report)
    print(f"{'admissible' if result.success else 'NOT admissible'}: {result.message}")
    z = result.z
    search_s = time.perf_counter() - start
    gait = optimizer.step(z)
    x, interior = optimizer.split(z)
    params = builder.params(x, interior)
    step = gait.step
    print(f"search: {search_s:.1f} s, {optimizer.evaluations} steps; equalities within "
          f"{np.abs(optimizer.equality(z)).max():.1e}; full periodicity {np.abs(gait.periodicity).max():.1e}")
    print(f"speed {step.step_length / step.duration:.4f} m/s, step {step.step_length:.4f} m "
          f"({step.step_length / 0.55:.3f} leg lengths), period {step.duration:.4f} s, peak torque "
          f"{gait.peak_torque:.2f} N m, eq. 68 cost {optimizer.objective(z):.2f} N^2 m s")
    margins = optimizer.margins(gait)
    for name, margin in margins.items():
        print(f"  {margin:9.4f}  {name}")
    fp, seconds = closed_loop_eigenvalues(robot, ground, params, x)
    magnitudes = np.abs(fp.eigenvalues)
    print(f"closed loop (deadbeat correction on), hybrid engine: fixed point moved {np.abs(fp.x - x).max():.1e}, "
          f"largest |eigenvalues| {np.round(magnitudes[:4], 4).tolist()} ({seconds:.1f} s)")
    frontal = None
    if args.frontal_output:
        fixed = frontal_output_params(robot, params, gait)
        fp_fixed, seconds = closed_loop_eigenvalues(robot, ground, fixed, x)
        frontal = np.abs(fp_fixed.eigenvalues)
        print(f"with swing_foot_com_frontal for the swing hip's roll: fixed point moved "
              f"{np.abs(fp_fixed.x - x).max():.1e}, largest |eigenvalues| {np.round(frontal[:4], 4).tolist()} "
              f"({seconds:.1f} s)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"speed_mps": step.step_length / step.duration, "step_length_m": step.step_length,
                       "period_s": step.duration, "x_minus": dict(zip(robot.section_names, map(float, x))),
                       "controller_params": params, "margins": margins, "search_s": search_s,
                       "steps_evaluated": optimizer.evaluations, "admissible": result.success, "message": result.message,
                       "periodicity": float(np.abs(gait.periodicity).max()),
                       "eigenvalue_magnitudes": magnitudes.tolist(),
                       "frontal_output_eigenvalue_magnitudes": None if frontal is None else frontal.tolist()}, f, indent=2)


if __name__ == "__main__":
    main()
