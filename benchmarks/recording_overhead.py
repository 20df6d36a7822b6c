"""What recording a run costs: `bipedsim run` with and without `--record`, wall time of each.

    python benchmarks/recording_overhead.py [SCENARIO ...] [--steps N] [--repeat K]

For each scenario (default: all), the walk alone and the walk with its trajectory kept and the .rrd
written (what `run --record` adds: sampling at the recording rate inside the loop, then poses,
energies and the blueprint sent in columns), each timed `--repeat` times in turns and the fastest kept.
The issue's target: at most 30 % more for a 300-step run. Not part of the tests.
"""

import argparse
import tempfile
import time
from pathlib import Path

from bipedsim import runner
from bipedsim.io.recording import ticks_per_frame, write_recording
from bipedsim.scenario import available_scenarios, load_scenario


def _timed(scenario, steps: int, record_to: Path | None) -> float:
    start = time.perf_counter()
    report = runner.run(scenario, steps, record_every=ticks_per_frame(scenario.control_period_s) if record_to else 0)
    if record_to:
        write_recording(record_to, report.setup.simulation(), report.result, scenario.name)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", help="scenario names (default: every scenario)")
    parser.add_argument("--steps", type=int, default=300, help="steps of each run (default: 300)")
    parser.add_argument("--repeat", type=int, default=2, help="timings of each; the fastest is kept (default: 2)")
    args = parser.parse_args()

    print(f"{'scenario':26s} {'run (s)':>9s} {'run --record (s)':>17s} {'overhead':>9s}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.scenarios or available_scenarios():
            scenario = load_scenario(name)
            plain, recorded = [], []
            for _ in range(args.repeat):
                plain.append(_timed(scenario, args.steps, None))
                recorded.append(_timed(scenario, args.steps, Path(tmp) / f"{name}.rrd"))
            print(f"{name:26s} {min(plain):9.2f} {min(recorded):17.2f} {min(recorded) / min(plain) - 1:9.1%}", flush=True)


if __name__ == "__main__":
    main()
