"""Cost of one flow evaluation of the hybrid engine, and of its two parts, per scenario.

    python benchmarks/flow_cost.py [SCENARIO ...] [--calls N]

At each scenario's initial state (post-impact, first domain): `HybridModel.flow` (dy/dt: the
controller's torques, then the constrained dynamics), the controller's `torques` alone and
`Dynamics.constrained_acceleration` alone, each the fastest of 5 timings of `--calls` calls, in
microseconds per call. Not part of the tests.
"""

import argparse
import timeit

import numpy as np

from bipedsim import runner
from bipedsim.scenario import available_scenarios, load_scenario
from controllers.base import ControlInput


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", help="scenario names (default: all)")
    parser.add_argument("--calls", type=int, default=2000, help="calls per timing (default: 2000)")
    args = parser.parse_args()

    print(f"{'scenario':28s}{'nv':>4s}{'flow us':>10s}{'controller us':>15s}{'constrained solve us':>22s}")
    for name in args.scenarios or available_scenarios():
        built = runner.setup(load_scenario(name))
        model = built.hybrid()
        q, v, pre_impact = built.initial_state()
        if pre_impact:
            q, v, _ = model.reset(model.section, q, v)
        domain, y = model.first_domain, np.concatenate([q, v])
        x = ControlInput(0.0, q, v, "left", 0, 0.0, domain)
        tau = built.robot.B @ built.controller.torques(x)

        def cost(call) -> float:
            return min(timeit.repeat(call, number=args.calls, repeat=5)) / args.calls * 1e6

        print(f"{name:28s}{built.robot.nv:4d}{cost(lambda: model.flow(0.0, y, domain)):10.1f}"
              f"{cost(lambda: built.controller.torques(x)):15.1f}"
              f"{cost(lambda: model.dynamics.constrained_acceleration(q, v, tau, domain.constraints)):22.1f}")


if __name__ == "__main__":
    main()
