"""bipedsim's rigid hybrid engine against Drake's compass-gait walker, side by side in one run.

    python benchmarks/peers/compass_gait.py [--steps 300] [--repeat 5] [--scenario-steps 20]

Both walk Goswami's passive compass gait: Drake's `CompassGaitParams` (checked here against
models/compass: hip mass 10 kg, leg mass 5 kg at 0.5 m from the hip, leg length 1 m, g = 9.81) on
Drake's default slope of 0.0525 rad (scenario compass-passive-slope with `scene.slope_deg` set to
it), from the initial state of Drake's example (examples/compass_gait/simulate.cc: legs together,
stance rate 0.4 rad/s, swing rate -2.0 rad/s in Drake's signs). Drake runs its `CompassGait` system
(C++, witness functions for the footstrike, its default RK3 at the example's accuracy 1e-4);
bipedsim runs `HybridModel.walk` at WALKING_TOLERANCE (the model from the same robot files as
MuJoCo's, Pinocchio dynamics, every admissibility check). Each is timed `--repeat` times from a fresh
start, the two taking turns so that both see the machine's load alike, and the fastest kept; both
wall times exclude building the model.

Drake is an optional extra (`pip install -e '.[peers]'`), never a runtime dependency: without it the
peer is skipped with a message and bipedsim alone is timed. Then the hybrid engine's real-time factor
on every scenario: the cost of generality, per degree of freedom. Not part of the tests.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass
from typing import Callable
import numpy as np

from bipedsim import runner
from bipedsim.engines.hybrid import WALKING_TOLERANCE
from bipedsim.scenario import available_scenarios, load_scenario

DRAKE_INITIAL_STATE = np.array([0.0, 0.0, 0.4, -2.0])
"""[stance, swing, stancedot, swingdot] of Drake's example, rad and rad/s."""
DRAKE_ACCURACY = 1e-4
"""The accuracy Drake's example sets on its simulator context."""
DRAKE_DEFAULT_SLOPE = 0.0525
"""rad, CompassGaitParams' default (read from Drake where it is installed)."""
DRAKE_SIGNS = -1.0
"""Drake's leg angles and rates have the opposite sign of models/compass's (positive: foot ahead)."""


@dataclass
class Walker:
    """One engine ready to walk on a slope (rad): `run` walks from a fresh start and returns its wall
    time (s), `summary` describes the last walk (simulated time, last period, post-impact state,
    parameters)."""

    slope: float
    run: Callable[[], float]
    summary: Callable[[], dict]


def drake_walker(steps: int) -> Walker | None:
    """Drake's CompassGait through `steps` footstrikes, or None without Drake.

    A monitored pass finds the footstrike times (the stance toe's position, a discrete state, moves
    at each; the monitor sees it moved one integration step later, so a strike is at the monitor call
    before). The timed passes then run a fresh simulator to the last strike with nothing in the loop
    and apply the strike's reset: the state there is the post-impact one."""
    try:
        from pydrake.examples import CompassGait
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder, EventStatus
        from pydrake.systems.primitives import ConstantVectorSource
    except ImportError:
        return None
    builder = DiagramBuilder()
    walker = builder.AddSystem(CompassGait())
    hip_torque = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(hip_torque.get_output_port(0), walker.get_input_port(0))
    diagram = builder.Build()

    def simulator():
        sim = Simulator(diagram)
        context = diagram.GetMutableSubsystemContext(walker, sim.get_mutable_context())
        context.get_mutable_continuous_state_vector().SetFromVector(DRAKE_INITIAL_STATE)
        sim.get_mutable_context().SetAccuracy(DRAKE_ACCURACY)
        sim.Initialize()
        return sim, context

    sim, context = simulator()
    seen = {"toe": context.get_discrete_state_vector()[0], "last": 0.0}
    strikes: list[float] = []

    def monitor(root_context):
        toe = diagram.GetSubsystemContext(walker, root_context).get_discrete_state_vector()[0]
        if toe != seen["toe"]:
            seen["toe"] = toe
            strikes.append(seen["last"])
        seen["last"] = root_context.get_time()
        return EventStatus.Succeeded()

    sim.set_monitor(monitor)
    sim.AdvanceTo(2.0 * steps)  # one call, so that the timed passes take the same integration steps
    if len(strikes) < steps:
        raise RuntimeError(f"Drake's walker made {len(strikes)} footstrikes in {2.0 * steps:g} s, not {steps}")
    last: dict = {}

    def run() -> float:
        sim, last["context"] = simulator()
        start = time.perf_counter()
        sim.AdvanceTo(strikes[steps - 1])
        sim.AdvancePendingEvents()  # the strike's reset, if it is still pending at the end time
        return time.perf_counter() - start

    def summary() -> dict:
        context = last["context"]
        params = context.get_numeric_parameter(0)  # CompassGaitParams
        return {"sim_time": strikes[steps - 1], "period": strikes[steps - 1] - strikes[steps - 2],
                "post_impact": DRAKE_SIGNS * context.get_continuous_state_vector().CopyToVector(),
                "parameters": {"hip mass": params.mass_hip(), "leg mass": params.mass_leg(),
                               "leg length": params.length_leg(), "hip to leg mass": params.center_of_mass_leg(),
                               "gravity": params.gravity()}}
    return Walker(context.get_numeric_parameter(0).slope(), run, summary)


def bipedsim_walker(slope: float, steps: int) -> Walker:
    """The hybrid engine through `steps` footstrikes of scenario compass-passive-slope on `slope`
    (rad), from Drake's initial state in our signs."""
    built = runner.setup(load_scenario("compass-passive-slope", [_slope_override(slope)]))
    model = built.hybrid(WALKING_TOLERANCE)
    q, v = model.state(DRAKE_SIGNS * DRAKE_INITIAL_STATE, model.first_domain)
    last: dict = {}

    def run() -> float:
        start = time.perf_counter()
        last["walked"] = model.walk(q, v, steps)
        return time.perf_counter() - start

    def summary() -> dict:
        walked = last["walked"]
        return {"sim_time": sum(s.duration for s in walked), "period": walked[-1].duration,
                "post_impact": built.robot.section_coordinates(walked[-1].q_next, walked[-1].v_next),
                "violations": sum(len(s.violations) for s in walked),
                "parameters": _compass_parameters(built.robot)}
    return Walker(slope, run, summary)


def _slope_override(slope: float) -> str:
    return f"scene.slope_deg={math.degrees(slope)!r}"


def _compass_parameters(robot) -> dict[str, float]:
    """models/compass's masses and lengths, read off its Pinocchio model: the hip body carries the
    root joint (its two slides, merged by the MJCF parser), each leg its hinge."""
    hip, leg = robot.model.inertias[1], robot.model.inertias[robot.model.getJointId("theta_left")]
    return {"hip mass": hip.mass, "leg mass": leg.mass, "leg length": robot.leg_length,
            "hip to leg mass": float(np.linalg.norm(leg.lever)), "gravity": float(np.linalg.norm(robot.model.gravity.linear))}


def scenario_rates(steps: int) -> list[tuple[str, int, int, float, float, float, str]]:
    """(scenario, nv, steps walked, simulated s, wall s, controller's share of the wall, note) of the
    hybrid engine at WALKING_TOLERANCE from each scenario's initial state."""
    from bipedsim.errors import Fall

    rows = []
    for name in available_scenarios():
        built = runner.setup(load_scenario(name))
        model = built.hybrid(WALKING_TOLERANCE)
        q, v, pre_impact = built.initial_state()
        if pre_impact:
            q, v, _ = model.reset(model.section, q, v)
        in_controller = _time_calls(built.controller, "torques")
        start, note = time.perf_counter(), ""
        try:
            walked = model.walk(q, v, steps)
        except Fall as fall:
            walked, note = [], f"fell: {fall}"
        wall = time.perf_counter() - start
        rows.append((name, built.robot.nv, len(walked), sum(s.duration for s in walked), wall, in_controller[0] / wall, note))
    return rows


def _time_calls(obj, method: str) -> list[float]:
    """Wrap obj.method to add its wall time into the returned one-element list, s."""
    spent, call = [0.0], getattr(obj, method)

    def timed(*args):
        start = time.perf_counter()
        try:
            return call(*args)
        finally:
            spent[0] += time.perf_counter() - start
    setattr(obj, method, timed)
    return spent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="footstrikes each engine walks (default: 300)")
    parser.add_argument("--repeat", type=int, default=5,
                        help="timings of each, taken in turns; the fastest is kept (default: 5)")
    parser.add_argument("--scenario-steps", type=int, default=20,
                        help="hybrid steps walked per scenario for the real-time factors (default: 20)")
    args = parser.parse_args()

    drake_engine = drake_walker(args.steps)
    if drake_engine is None:
        print("Drake is not installed (pip install -e '.[peers]'): the peer is skipped, bipedsim alone is timed "
              "on Drake's default slope, 0.0525 rad.")
    slope = drake_engine.slope if drake_engine is not None else DRAKE_DEFAULT_SLOPE
    walkers = {"bipedsim hybrid": bipedsim_walker(slope, args.steps)}
    if drake_engine is not None:
        walkers["Drake CompassGait"] = drake_engine
    walls = {name: [] for name in walkers}
    for _ in range(args.repeat):  # interleaved, so that both see the machine alike
        for name, walker in walkers.items():
            walls[name].append(walker.run())
    engines = [(name, {**walker.summary(), "wall": min(walls[name])}) for name, walker in walkers.items()]
    ours, drake = engines[0][1], (engines[1][1] if drake_engine is not None else None)
    print(f"Passive compass gait, {args.steps} footstrikes from Drake's example state, slope {slope:g} rad "
          f"(fastest of {args.repeat}, the engines taking turns)")
    print(f"  {'':28s}" + "".join(f"{name:>20s}" for name, _ in engines))
    for key in ours["parameters"]:
        print(f"  {key:28s}" + "".join(f"{e['parameters'][key]:20.6g}" for _, e in engines))
    print(f"  {'wall time (s)':28s}" + "".join(f"{e['wall']:20.4f}" for _, e in engines))
    print(f"  {'simulated (s)':28s}" + "".join(f"{e['sim_time']:20.4f}" for _, e in engines))
    print(f"  {'real-time factor':28s}" + "".join(f"{e['sim_time'] / e['wall']:20.0f}" for _, e in engines))
    print(f"  {'last period (s)':28s}" + "".join(f"{e['period']:20.6f}" for _, e in engines))
    for i, label in enumerate(("stance", "swing", "stance rate", "swing rate")):
        print(f"  {'post-impact ' + label:28s}" + "".join(f"{e['post_impact'][i]:20.6f}" for _, e in engines))
    print(f"  admissibility violations (bipedsim): {ours['violations']}")
    exact = runner.analyze(load_scenario("compass-passive-slope", [_slope_override(slope)]), "hybrid")
    print(f"  reference: the gait's fixed point by Newton's method at ANALYSIS_TOLERANCE has period {exact.period:.6f} s; "
          + ", ".join(f"{name} {e['period'] - exact.period:+.1e} s" for name, e in engines) + " from it")
    if drake:
        mismatch = [k for k in ours["parameters"] if not math.isclose(ours["parameters"][k], drake["parameters"][k])]
        if mismatch:
            print(f"  PARAMETERS DIFFER: {', '.join(mismatch)}: the comparison is not like for like")
        print(f"  wall-time ratio bipedsim / Drake: {ours['wall'] / drake['wall']:.2f} (target <= 5)")
        print(f"  period difference: {ours['period'] - drake['period']:.2e} s (target |.| <= 1e-4); "
              f"post-impact state difference: {np.abs(ours['post_impact'] - drake['post_impact']).max():.2e} (max over coordinates)")

    print(f"\nHybrid engine at WALKING_TOLERANCE = {WALKING_TOLERANCE:g}, {args.scenario_steps} steps from each "
          "scenario's initial state")
    print(f"  {'scenario':28s}{'nv':>4s}{'steps':>7s}{'simulated s':>13s}{'wall s':>9s}{'real-time factor':>18s}"
          f"{'in the controller':>19s}")
    for name, nv, steps, sim_time, wall, controller, note in scenario_rates(args.scenario_steps):
        print(f"  {name:28s}{nv:4d}{steps:7d}{sim_time:13.2f}{wall:9.2f}{sim_time / wall if steps else 0:18.1f}"
              f"{controller:19.0%}  {note}")


if __name__ == "__main__":
    main()
