"""The `bipedsim` command: list scenarios, describe a robot model, run a scenario in MuJoCo, analyze its
periodic gait, draw an SHS walker's footprints, sweep a scenario key, tabulate the symmetric hybrid
systems of Razavi et al. 2017.

Exit status: 0 when the requested steps were walked (or the analysis succeeded), 1 when the walker
fell (or Newton's method failed), 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from bipedsim.errors import BipedsimError, FixedPointError, InputError
from bipedsim.scenario import available_scenarios, load_scenario

RECORD_RATE_HZ = 100.0
"""Frames per second of simulation time in a rerun recording."""


def _progress(total: int, stream=sys.stderr):
    """A one-line progress bar on a terminal; silent when stderr is not a terminal."""
    if not stream.isatty():
        return None
    width = 40

    def show(done: int) -> None:
        filled = width * done // total
        stream.write(f"\r  [{'#' * filled}{'.' * (width - filled)}] {done}/{total} steps")
        if done == total:
            stream.write("\n")
        stream.flush()

    return show


def _table(rows: list[tuple[str, str]]) -> str:
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def _fmt(x, unit: str = "", digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{digits}g} {unit}".rstrip()


def _writable(option: str, path: str | None) -> None:
    """Fail before a long run if an output file cannot be written."""
    if not path:
        return
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).touch()
    except OSError as exc:
        raise InputError(f"{option} {path}: cannot write there: {exc.strerror}") from exc


def _write_json(path: str | None, data: dict) -> None:
    if path:
        Path(path).write_text(json.dumps(data, indent=2) + "\n")


def cmd_list(args) -> int:
    for name in available_scenarios():
        try:
            description = load_scenario(name).description
        except InputError as exc:
            description = f"(invalid: {exc})"
        print(f"{name:28s} {description}")
    return 0


def cmd_model(args) -> int:
    """What a user needs to know about a robot: source, sizes, mass, contacts, domains, section, roles,
    actuator limits and the measured MuJoCo <-> Pinocchio discrepancy."""
    from bipedsim.model.report import describe
    from bipedsim.model.robot import load_robot

    _writable("--json", args.json)
    info = describe(load_robot(args.name))
    _write_json(args.json, info)
    limits = info["actuator_limits"]
    rows = [
        ("source", f"{info['source']}: {info['source_file']}"),
        ("nq, nv, nu", f"{info['nq']}, {info['nv']}, {info['nu']}"),
        ("mass", _fmt(info["mass_kg"], "kg")),
        ("contact points", ", ".join(f"{c['leg']} {c['name']} (site {c['site']}, sensor {c['sensor']})"
                                     for c in info["contact_points"])),
    ]
    for d in info["domains"]:
        guard = d["guard"]
        ends = {"foot_height": lambda g: f"{g['contact_point']} reaches the ground",
                "joint": lambda g: f"{g['joint']} reaches {g['value']:g} ({'+' if g['direction'] > 0 else '-'})",
                "lift_off": lambda g: f"{g['contact']} lifts off"}[guard["kind"]](guard)
        impact = "no impact" if d["impact"] is None else "impact onto " + ", ".join(d["impact"])
        rows.append((f"domain {d['name']}", f"holds {', '.join(d['holds'])}; ends when {ends}; {impact}"
                                            f"{'; relabels' if d['relabel'] else ''}; then {d['next']}"))
    section = list(info["section"].items())[:len(info["section"]) // 2]
    rows += [
        ("section", ", ".join(f"{name} = {coordinate}" for name, coordinate in section) + " (and their rates)"),
        ("roles", ", ".join(f"{role} = {c}" for role, c in info["roles"].items()) or "-"),
        ("scuffing exemption", "yes (swing foot contact off until armed)" if info["scuffing_exemption"] else "no"),
        ("actuator limits (N m)", ", ".join(f"{a} {'unlimited' if r is None else f'{r[0]:g}..{r[1]:g}'}"
                                      for a, r in limits.items()) or "-"),
        ("MuJoCo vs Pinocchio", f"max relative discrepancy {info['max_discrepancy']:.2g} over "
                                f"{info['discrepancy_states']} random states ("
                                + ", ".join(f"{k} {v:.1g}" for k, v in info["discrepancy"].items()) + ")"),
    ]
    if args.json:
        rows.append(("json", args.json))
    print(f"{info['name']}: {info['description']}")
    print(_table(rows))
    return 0


def cmd_run(args) -> int:
    from bipedsim import runner

    scenario = load_scenario(args.scenario, args.set)
    _writable("--json", args.json)
    _writable("--record", args.record)
    steps = args.steps or scenario.steps
    record_every = max(1, round(1.0 / (RECORD_RATE_HZ * scenario.control_period_s))) if args.record else 0
    print(f"{scenario.name}: {scenario.description}")
    report = runner.run(scenario, steps, record_every=record_every, progress=_progress(steps))
    summary = report.summary()
    _write_json(args.json, summary)
    if args.record:
        from bipedsim.io.recording import write_recording

        write_recording(Path(args.record), report.setup.simulation(), report.result, scenario.name)

    if summary["fell"]:
        outcome = f"FELL at step {summary['steps_completed']}: {summary['fall_reason']}"
    elif summary["converged"]:
        outcome = f"walked {steps} steps, converged to a period-{summary['period']} gait"
    else:
        outcome = f"walked {steps} steps, not converged (tolerance {scenario.tolerance:g} over {scenario.window} steps)"
    rows = [
        ("outcome", outcome),
        ("steps", f"{summary['steps_completed']} / {steps}"),
        ("Poincare residual", _fmt(summary["poincare_residual"])),
        ("mean speed", _fmt(summary["mean_speed_mps"], "m/s")),
        ("mean step length", _fmt(summary["mean_step_length_m"], "m")),
        ("mean step period", _fmt(summary["mean_period_s"], "s")),
        ("min normal force", _fmt(summary["min_normal_force_N"], "N")),
        ("max friction ratio", f"{_fmt(summary['max_friction_ratio'])} (mu = {scenario.friction:g})"),
        ("swing foot", f"{_fmt(summary['min_swing_clearance_m'], 'm')} clearance at least, {summary['swing_scuffs']} "
                       f"scuffs" + (" (scuffing exemption: contact off until armed)" if summary["scuffing_exemption"] else "")),
        ("simulated / wall time", f"{_fmt(summary['sim_time_s'], 's')} / {_fmt(summary['wall_time_s'], 's', 3)}"),
    ]
    if summary["last_pre_impact"]:
        rows.append(("last pre-impact state", ", ".join(f"{k} = {v:.5f}" for k, v in summary["last_pre_impact"].items())))
    for label, path in (("json", args.json), ("recording", args.record)):
        if path:
            rows.append((label, path))
    print(_table(rows))
    return 1 if summary["fell"] else 0


def cmd_analyze(args) -> int:
    from bipedsim import runner

    scenario = load_scenario(args.scenario, args.set)
    _writable("--json", args.json)
    engines = ("hybrid", "mujoco") if args.engine == "both" else (args.engine,)
    results = {}
    for engine in engines:
        try:
            results[engine] = runner.analyze(scenario, engine).summary()
        except FixedPointError as exc:
            print(f"{scenario.name} ({engine}): no fixed point: {exc}", file=sys.stderr)
            return 1
    if len(engines) == 1:
        _write_json(args.json, results[engines[0]])
    else:
        _write_json(args.json, {**results, "difference": runner.difference(results["mujoco"], results["hybrid"])})

    first = results[engines[0]]
    columns = list(engines) + (["mujoco - hybrid"] if len(engines) == 2 else [])

    def row(label: str, values: list[float | None], digits: int) -> tuple[str, str]:
        if len(engines) == 2:
            values = values + [None if None in values else values[1] - values[0]]
        return label, "  ".join(" " * 16 if x is None else f"{x:16.{digits}f}" for x in values)

    def magnitude(engine: str, i: int) -> float | None:
        magnitudes = results[engine]["eigenvalue_magnitudes"]
        return magnitudes[i] if i < len(magnitudes) else None  # fewer: neutral coordinates left out

    rows = [("", "  ".join(f"{c:>16s}" for c in columns))]
    rows += [row(n, [results[e]["fixed_point"][n] for e in engines], 6) for n in first["fixed_point"]]
    rows += [row(f"|eigenvalue {i + 1}|", [magnitude(e, i) for e in engines], 4)
             for i in range(max(len(results[e]["eigenvalue_magnitudes"]) for e in engines))]
    neutral = {e: results[e]["neutral_coordinates"] for e in engines if results[e]["neutral_coordinates"]}
    rows += [(f"neutral ({e})", f"{', '.join(names)}: eigenvalue 1 left out") for e, names in neutral.items()]
    rows.append(row("period (s)", [results[e]["period_s"] for e in engines], 5))
    rows.append(("stable", "  ".join(f"{str(results[e]['stable']):>16s}" for e in engines)))
    if "hybrid" in results:
        violations = results["hybrid"]["violations"]
        rows.append(("admissible (hybrid)", "yes" if not violations else
                     f"NO, {len(violations)} violation(s); first: {violations[0]}"))
    section = first["section_domain"]
    print(f"{scenario.name}: period-one gait on the section at the guard of domain '{section}' "
          "(hybrid: the rigid state there; mujoco: the state just before its event)")
    print(_table(rows))
    return 0


def cmd_sweep(args) -> int:
    """One MuJoCo run per value of a scenario key: does each walk and converge, and how fast?"""
    import os

    from bipedsim import runner

    load_scenario(args.scenario, args.set)  # a bad scenario fails before any run
    _writable("--json", args.json)
    rows = runner.sweep(args.scenario, args.key, args.values, args.steps, args.set, args.workers or os.cpu_count() or 1)
    _write_json(args.json, {"scenario": args.scenario, "key": args.key, "steps": args.steps, "rows": rows})
    speeds = [r["mean_speed_mps"] for r in rows]
    walked = all(r["steps_completed"] == args.steps and r["converged"] for r in rows)
    trend = "not monotonic"
    if walked and all(b > a for a, b in zip(speeds, speeds[1:])):
        trend = "increasing"
    elif walked and all(b < a for a, b in zip(speeds, speeds[1:])):
        trend = "decreasing"
    print(f"{args.scenario}: {args.key} swept, {args.steps} steps each in MuJoCo")
    lines = [(args.key, "    steps  converged  speed (m/s)  step (m)  period (s)")]
    for r in rows:
        outcome = f"{r['steps_completed']:>5d}  {str(r['converged']):>9s}"
        if r["fell"]:
            lines.append((str(r["value"]), f"{outcome}  fell: {r['fall_reason']}"))
        else:
            lines.append((str(r["value"]), f"{outcome}  {r['mean_speed_mps']:11.4f}  {r['mean_step_length_m']:8.4f}"
                                           f"  {r['mean_period_s']:10.4f}"))
    lines.append(("mean speed", trend if walked else "not every run walked and converged"))
    print(_table(lines))
    return 0 if walked else 1


def cmd_shs_table(args) -> int:
    """Example 26 (3D LIP with a force, x0 = 0.3, y0 = 0.4, omega^2 = 9): the limit cycle and eigenvalues
    of each case of the paper's Table 1, beside its Table 2."""
    from bipedsim.theory import shs

    rows = shs.lip3d_force_table()
    _write_json(args.json, rows)
    keys = ("L", "K", "lambda1", "lambda1_shs", "lambda2", "lambda2_shs")
    lines = [("case (F0, c1, c2)", "  ".join(f"{k:>11s}" for k in keys))]
    for row, (case, force, c1, c2) in zip(rows, shs.TABLE1):
        lines.append((f"{case} ({force:g}, {c1:g}, {c2:g})", "  ".join(f"{row[k]:11.4f}" for k in keys)))
        lines.append(("  paper (Table 2)", "  ".join(f"{v:11.3f}" for v in shs.TABLE2[case])))
    print("3D LIP with a force along x (Razavi et al. 2017, Example 26): PSHS limit cycles (L*, K*), their "
          "eigenvalues, and the SHS's at the same K*")
    print(_table(lines))
    return 0


def cmd_footprint(args) -> int:
    """Figs. 18-19 of Razavi et al. 2017 for an SHS scenario: hip and COM paths beside the SHS ally's,
    and the step-start kinetic energies of MuJoCo walks from five energies."""
    from bipedsim import runner
    from bipedsim.theory import footprint

    scenario = load_scenario(args.scenario, args.set)
    _writable("--out", args.out)
    _writable("--json", args.json)
    result = footprint.footprints(runner.setup(scenario), args.steps)
    footprint.draw(result, Path(args.out), f"{scenario.name}: {scenario.description}")
    _write_json(args.json, result.summary())
    final = [f"{e[-1]:.4f}" for e in result.energies]
    print(f"{scenario.name}: footprints (Razavi et al. 2017, Figs. 18-19)")
    print(_table([
        ("step-start kinetic energy", "rates x " + ", ".join(f"{s:g}" for s in footprint.ENERGY_SCALES) + " (J/kg)"),
        ("  at step 0", ", ".join(f"{e[0]:.4f}" for e in result.energies)),
        (f"  at step {len(result.energies[0]) - 1}", ", ".join(final)),
        ("mean COM x ahead of the stance foot", f"SHS {1000 * result.shs_mean_com_x:.2f} mm, MuJoCo "
         f"{1000 * result.walk_mean_com_x:.2f} mm (last {result.tail} steps)"),
        ("figure", args.out),
    ] + ([("json", args.json)] if args.json else [])))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="bipedsim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="print every scenario with a one-line description").set_defaults(func=cmd_list)

    model = sub.add_parser("model", help="describe a robot model: source, sizes, contacts, domains, section, "
                                         "limits, MuJoCo vs Pinocchio discrepancy")
    model.add_argument("name", help="model folder in models/")
    model.add_argument("--json", metavar="FILE", help="write the description as JSON to FILE")
    model.set_defaults(func=cmd_model)

    def scenario_args(p):
        p.add_argument("scenario", help="scenario name (scenarios/NAME.toml) or path to a .toml file")
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override a scenario value by its dotted key, e.g. scene.slope_deg=4.0 (degrees)")
        p.add_argument("--json", metavar="FILE", help="write the results as JSON to FILE")

    run = sub.add_parser("run", help="simulate a scenario in MuJoCo")
    scenario_args(run)
    run.add_argument("--steps", type=int, help="number of steps to walk (default: the scenario's)")
    run.add_argument("--record", metavar="FILE.rrd", help=f"write a rerun recording ({RECORD_RATE_HZ:g} frames per simulated second)")
    run.set_defaults(func=cmd_run)

    analyze = sub.add_parser("analyze", help="find the periodic gait and its Poincare eigenvalues")
    scenario_args(analyze)
    analyze.add_argument("--engine", choices=("hybrid", "mujoco", "both"), default="hybrid",
                         help="hybrid: rigid-contact model; mujoco: the MuJoCo loop; both: side by side")
    analyze.set_defaults(func=cmd_analyze)

    prints = sub.add_parser("footprint", help="hip and COM footprints of an SHS scenario beside its SHS ally "
                                              "(Razavi et al. 2017, Figs. 18-19)")
    scenario_args(prints)
    prints.add_argument("--out", required=True, metavar="FILE.png", help="the figure (png, svg or pdf)")
    prints.add_argument("--steps", type=int, default=40, help="steps of each MuJoCo walk (default: 40)")
    prints.set_defaults(func=cmd_footprint)

    sweep = sub.add_parser("sweep", help="walk a scenario once per value of one of its keys (e.g. a speed sweep)")
    sweep.add_argument("scenario", help="scenario name (scenarios/NAME.toml) or path to a .toml file")
    sweep.add_argument("key", help="dotted key to sweep, e.g. controller.params.pitch")
    sweep.add_argument("values", nargs="+", help="its values (read as TOML, like --set)")
    sweep.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override another scenario value")
    sweep.add_argument("--steps", type=int, default=100, help="steps of each run (default: 100)")
    sweep.add_argument("--workers", type=int, help="processes running the walks (default: one per core)")
    sweep.add_argument("--json", metavar="FILE", help="write the rows as JSON to FILE")
    sweep.set_defaults(func=cmd_sweep)

    table = sub.add_parser("shs-table", help="the symmetric-hybrid-system table of Razavi et al. 2017 (Example 26)")
    table.add_argument("--json", metavar="FILE", help="write the rows as a JSON list to FILE")
    table.set_defaults(func=cmd_shs_table)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "steps", None) is not None and args.steps < 1:
        print("bipedsim: error: --steps: expected a positive number of steps", file=sys.stderr)
        return 2
    if getattr(args, "workers", None) is not None and args.workers < 1:
        print("bipedsim: error: --workers: expected a positive number of processes", file=sys.stderr)
        return 2
    try:
        return args.func(args)
    except InputError as exc:
        print(f"bipedsim: error: {exc}", file=sys.stderr)
        return 2
    except BipedsimError as exc:
        print(f"bipedsim: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # output piped into a command that stopped reading (e.g. head)
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
