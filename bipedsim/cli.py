"""The `bipedsim` command: list scenarios, describe a robot model, run a scenario in MuJoCo, analyze its
periodic gait, draw report figures, compare two gaits, draw an SHS walker's footprints, sweep a
scenario key, stress a gait, map its basin of attraction, time where a walk's and an analysis's
time goes, tabulate the symmetric hybrid systems of Razavi et al. 2017.

Exit status: 0 when the requested steps were walked (or the analysis succeeded), 1 when the walker
fell (or Newton's method failed), 2 for bad input; a `run` ended by SIGINT or SIGTERM, 128 + the
signal's number (130, 143).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from bipedsim.errors import BipedsimError, FixedPointError, InputError
from bipedsim.runner import STRESS_KINDS
from bipedsim.scenario import available_scenarios, load_scenario



def _bar(args, total: int | None, unit: str, what: str):
    """A progress bar on stderr (tqdm): off with --quiet and when stderr is not a terminal."""
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, desc=what, leave=False, file=sys.stderr,
                disable=True if getattr(args, "quiet", False) else None)


def _steps_progress(bar):
    """A run's progress callback (steps completed so far) driving `bar`."""
    return lambda done: bar.update(done - bar.n)


def _table(rows: list[tuple[str, str]]) -> str:
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def _fmt(x, unit: str = "", digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{digits}g} {unit}".rstrip()


def _workers(args) -> int:
    """--workers, else one process per core."""
    return args.workers or os.cpu_count() or 1


DEFAULT_CACHE = Path("out") / "cache"
"""Where batches of walks keep their finished runs unless told otherwise (relative to the working directory)."""


def _batch(args, bar):
    """Where a batch of walks runs (--workers, or --scheduler: a Dask cluster) and keeps its finished runs
    (--cache, off with --no-cache), ticking `bar` as each finishes."""
    from bipedsim.batch import Batch, RunCache

    cache = None if args.no_cache else Path(args.cache)
    if cache is not None:
        _writable("--cache", str(cache / ".probe"))
    return Batch(_workers(args), args.scheduler, RunCache(cache) if cache else None, bar.update)


def _kept(batch) -> str:
    """What a batch's run cache did, for its command's summary."""
    cache = batch.cache
    if cache is None:
        return "every walk walked (--no-cache)"
    return f"{cache.read} walk{'s' * (cache.read != 1)} read back from {cache.directory}, {cache.kept} walked and kept there"


def _writable(option: str, path: str | None) -> None:
    """Fail before a long run if an output file cannot be written (a file this creates to find out is
    removed again: a run that fails writes nothing rather than an empty file)."""
    if not path:
        return
    file = Path(path)
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        existed = file.exists()
        file.touch()
        if not existed:
            file.unlink()
    except OSError as exc:
        raise InputError(f"{option} {path}: cannot write there: {exc.strerror}") from exc


def _write_json(path: str | None, data: dict) -> None:
    if path:
        Path(path).write_text(json.dumps(data, indent=2) + "\n")


def cmd_list(args) -> int:
    rows = [("scenario", "robot            controller  description")]
    for name in available_scenarios():
        try:
            s = load_scenario(name)
            rows.append((name, f"{s.robot:16s} {s.controller:11s} {s.description}"))
        except InputError as exc:
            rows.append((name, f"(invalid: {exc})"))
    print(_table(rows))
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


def _outcome(summary: dict) -> str:
    """One line on how a run ended: fell, converged, or not (and whether it was too short to tell)."""
    steps, window = summary["steps_completed"], summary["convergence_window"]
    tolerance, residual = summary["convergence_tolerance"], summary["poincare_residual"]
    if summary["fell"]:
        return f"FELL at step {steps}: {summary['fall_reason']}"
    if summary["converged"]:
        return f"walked {steps} steps, converged to a period-{summary['period']} gait"
    if steps < window + 1:
        return (f"walked {steps} steps: too few to judge convergence (the {window}-step window needs "
                f"{window + 1}; convergence.window sets it)")
    if residual is not None and residual < tolerance:
        return (f"walked {steps} steps, settling (last change {residual:.2g}) but not yet within {tolerance:g} over "
                f"the last {window} steps: the run is shorter than its transient and the window need; walk more steps")
    return f"walked {steps} steps, not converged (tolerance {tolerance:g} over {window} steps)"


def _record_every(scenario) -> int:
    from bipedsim.io.recording import ticks_per_frame

    return ticks_per_frame(scenario.control_period_s)


@contextmanager
def _interruptible():
    """While a run walks and writes its files, SIGINT (Ctrl-C) and SIGTERM do not kill it: the walk ends at
    its next check as a fall, 'interrupted (SIGINT)', and the files are written whole. Yields the
    signals received, in order; the old handlers are back afterwards."""
    received: list[signal.Signals] = []
    previous = {s: signal.signal(s, lambda signum, frame: received.append(signal.Signals(signum)))
                for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield received
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _peak_torques(summary: dict) -> str:
    """Each actuator's peak |u| over the run, with its share of the actuator's limit where it has one."""
    peaks, shares = summary["peak_torque_by_actuator_Nm"], summary["peak_torque_of_limit"]
    if not peaks:
        return "-"
    return ", ".join(f"{name} {_fmt(peak, 'N m')}" + (f" ({100 * shares[name]:.0f} % of its limit)" if name in shares else "")
                     for name, peak in peaks.items())


def _shares(shares: dict[str, float]) -> str:
    """'knee_free 61.8 %, knee_locked 38.2 %': each domain's share of the step time."""
    return ", ".join(f"{name} {100 * share:.1f} %" for name, share in shares.items())


def cmd_run(args) -> int:
    from bipedsim import runner

    scenario = load_scenario(args.scenario, args.set)
    _writable("--json", args.json)
    _writable("--record", args.record)
    steps = args.steps or scenario.steps
    print(f"{scenario.name}: {scenario.description}")
    with _interruptible() as received:
        with _bar(args, steps, "step", "walking") as bar:
            report = runner.run(scenario, steps, record_every=_record_every(scenario) if args.record else 0,
                                progress=_steps_progress(bar),
                                interrupted=lambda: received[0].name if received else None)
        summary = {"overrides": list(args.set), **report.summary()}
        _write_json(args.json, summary)
        if args.record:
            from bipedsim.io.recording import write_recording

            write_recording(Path(args.record), report.setup.simulation(disturbed=True), report.result, scenario.name)

    rows = [
        ("outcome", _outcome(summary)),
        ("steps", f"{summary['steps_completed']} / {steps}"),
        ("Poincare residual", _fmt(summary["poincare_residual"])),
        ("mean speed", _fmt(summary["mean_speed_mps"], "m/s")),
        ("mean step length", _fmt(summary["mean_step_length_m"], "m")),
        ("mean step period", _fmt(summary["mean_period_s"], "s")),
        ("min normal force", _fmt(summary["min_normal_force_N"], "N")),
        ("max friction ratio", f"{_fmt(summary['max_friction_ratio'])} (mu = {scenario.friction:g})"),
        ("peak torque", _peak_torques(summary)),
        ("swing foot", f"{_fmt(summary['min_swing_clearance_m'], 'm')} clearance at least, {summary['swing_scuffs']} "
                       f"scuffs" + (" (scuffing exemption: contact off until armed)" if summary["scuffing_exemption"] else "")),
        ("simulated / wall time", f"{_fmt(summary['sim_time_s'], 's')} / {_fmt(summary['wall_time_s'], 's', 3)}"),
    ]
    if summary["domain_shares"] and len(summary["domain_shares"]) > 1:
        rows.insert(5, ("domain shares", _shares(summary["domain_shares"])))
    for kind, values in summary["disturbances"].items():
        rows.append((kind, ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in values.items())))
    if summary["last_pre_impact"]:
        rows.append(("last pre-impact state", ", ".join(f"{k} = {v:.5f}" for k, v in summary["last_pre_impact"].items())))
    for label, path in (("json", args.json), ("recording", args.record)):
        if path:
            rows.append((label, path))
    print(_table(rows))
    if received:
        return 128 + received[0]
    return 1 if summary["fell"] else 0


def _record_analysis(analysis, path: Path) -> None:
    """`analyze --record`: one step of the orbit through the fixed point, on the analysed engine, and
    the eigenvalues."""
    from bipedsim.io.recording import write_analysis_recording
    from bipedsim.io.samples import hybrid_step_samples

    built, fp = analysis.setup, analysis.fixed_point
    sim = built.simulation()
    if analysis.engine == "mujoco":
        orbit = sim.section_to_section(fp.x, record_every=_record_every(built.scenario))[2]
        samples = orbit.trajectory.arrays()
    else:
        model, orbit = built.hybrid(), None
        samples = hybrid_step_samples(model, model.gait_step(fp.x))
    write_analysis_recording(path, sim, samples, f"{built.scenario.name}-{analysis.engine}", fp.eigenvalues, orbit)


def _engine_path(path: str, engine: str, engines: tuple[str, ...]) -> Path:
    """The recording of one engine: PATH itself, or PATH-ENGINE.rrd when both engines are analysed."""
    p = Path(path)
    return p if len(engines) == 1 else p.with_name(f"{p.stem}-{engine}{p.suffix}")


def _eigenvalue_text(w: list[float]) -> str:
    re, im = w
    return f"{re:.4f}" if abs(im) < 5e-5 else f"{re:.4f}{im:+.4f}i"


def _continuation(args, engines: tuple[str, ...]) -> int:
    """`analyze --continue KEY FROM TO N`: the period-one branch along KEY, a table per engine."""
    from bipedsim import runner

    key, lo, hi, n = args.continue_
    try:
        lo, hi, n = float(lo), float(hi), int(n)
    except ValueError:
        raise InputError(f"--continue {key} {lo} {hi} {n}: expected KEY FROM TO N with numbers FROM, TO and "
                         "a whole number N") from None
    if n < 2 or lo == hi:
        raise InputError(f"--continue: expected N >= 2 values between two different ends; got N = {n} from {lo:g} to {hi:g}")
    if args.record:
        raise InputError("--record draws one fixed point; it cannot be combined with --continue")
    load_scenario(args.scenario, args.set + [f"{key}={lo!r}"])  # an unknown or ill-typed key fails here
    values = [float(x) for x in np.linspace(lo, hi, n)]
    results = {}
    for engine in engines:
        with _bar(args, None, "map", f"{engine}: continuation in {key}") as bar:
            rows = runner.continuation(args.scenario, key, values, engine, args.set, progress=bar.update,
                                       workers=_workers(args))
        results[engine] = {"rows": rows, "bifurcations": runner.bifurcations(rows)}
    _write_json(args.json, {"scenario": args.scenario, "key": key, **(
        {"engine": engines[0], **results[engines[0]]} if len(engines) == 1 else results)})
    for engine in engines:
        rows = results[engine]["rows"]
        names = next((list(r["fixed_point"]) for r in rows if "fixed_point" in r), [])
        print(f"{args.scenario} ({engine}): period-one branch along {key}")
        header = [f"{key:>14s}"] + [f"{c:>14s}" for c in names] + [f"{'max |eigenvalue|':>17s}", "  largest eigenvalue", "  stable"]
        print("  " + "".join(header))
        for r in rows:
            if "error" in r:
                print(f"  {r['value']:14.6g}  no fixed point: {r['error']}")
                continue
            cells = [f"{r['value']:14.6g}"] + [f"{x:14.6f}" for x in r["fixed_point"].values()]
            cells += [f"{r['max_abs_eigenvalue']:17.4f}", f"{_eigenvalue_text(r['eigenvalues'][0]):>20s}", f"  {str(r['stable']):>6s}"]
            print("  " + "".join(cells))
        for b in results[engine]["bifurcations"]:
            lo_b, hi_b = b["between"]
            print(f"  between {key} = {lo_b:g} and {hi_b:g} (|eigenvalue| = 1 at about {b['estimate']:.4g}) the orbit "
                  f"{b['change']}: {b['kind']}, eigenvalue {_eigenvalue_text(b['eigenvalue'])} on the unstable side")
    return 0 if all("error" not in r for e in engines for r in results[e]["rows"]) else 1


def cmd_analyze(args) -> int:
    from bipedsim import runner

    engines = ("hybrid", "mujoco") if args.engine == "both" else (args.engine,)
    _writable("--json", args.json)
    if args.continue_:
        return _continuation(args, engines)
    scenario = load_scenario(args.scenario, args.set)
    for engine in engines:
        _writable("--record", args.record and str(_engine_path(args.record, engine, engines)))
    results = {}
    for engine in engines:
        try:
            with _bar(args, None, "map", f"{engine}: return maps") as bar:
                analysis = runner.analyze(scenario, engine, progress=bar.update, workers=_workers(args))
        except FixedPointError as exc:
            print(f"{scenario.name} ({engine}): no fixed point: {exc}", file=sys.stderr)
            _write_json(args.json, {"scenario": scenario.name, "engine": engine, "error": str(exc), **results})
            return 1
        results[engine] = analysis.summary()
        if args.record:
            _record_analysis(analysis, _engine_path(args.record, engine, engines))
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
    rows += [(f"domain shares ({e})", _shares(results[e]["domain_shares"])) for e in engines
             if len(results[e]["domain_shares"] or ()) > 1]
    rows.append(("stable", "  ".join(f"{str(results[e]['stable']):>16s}" for e in engines)))
    if "hybrid" in results:
        violations = results["hybrid"]["violations"]
        rows.append(("admissible (hybrid)", "yes" if not violations else
                     f"NO, {len(violations)} violation(s); first: {violations[0]}"))
    if args.record:
        rows += [(f"recording ({e})", str(_engine_path(args.record, e, engines))) for e in engines]
    section = first["section_domain"]
    print(f"{scenario.name}: period-one gait on the section at the guard of domain '{section}' "
          "(hybrid: the rigid state there; mujoco: the state just before its event)")
    print(_table(rows))
    return 0


def cmd_optimize(args) -> int:
    """A periodic HZD gait from the scenario's cold start ([optimize]), its closed-loop eigenvalues, and
    the gait file that the scenario's controller.gait loads."""
    import time

    from bipedsim import runner
    from bipedsim.io.gait_file import write_gait
    from bipedsim.scenario import load_gait_search

    search = load_gait_search(args.scenario, args.set)
    out = args.out or search.gait_file
    if out is None:
        raise InputError(f"{search.source}: key 'controller.gait': empty, so the gait has nowhere to go; name the "
                         "file with --out FILE.json")
    if args.max_eigenvalue is not None and not args.max_eigenvalue > 0:
        raise InputError(f"--max-eigenvalue {args.max_eigenvalue:g}: expected a positive bound")
    _writable("--out", str(out))
    _writable("--json", args.json)
    start = time.perf_counter()

    def progress(phase: str, iteration: int, values: dict[str, float]) -> None:
        if not args.quiet:
            print(f"  {time.perf_counter() - start:7.1f} s  {phase} {iteration:3d}: " +
                  ", ".join(f"{k} {v:.3g}" for k, v in values.items()), file=sys.stderr, flush=True)

    designed, gait = runner.optimize(search, args.max_eigenvalue, progress, args.minimize_cost,
                                     _workers(args), args.set)
    write_gait(out, gait)
    summary = {"scenario": search.name, "gait_file": str(out), **gait.to_json()}
    _write_json(args.json, summary)
    found, seconds = designed.search, designed.seconds
    rows = [("admissible", f"{'yes' if found.success else 'NO'} ({found.message})"),
            ("time to solution", ", ".join(f"{k} {v:.1f} s" for k, v in seconds.items()) +
             f"; {designed.steps_evaluated} hybrid-model steps"),
            ("speed", f"{gait.speed_mps:.4f} m/s"), ("step length", f"{gait.step_length_m:.4f} m"),
            ("period", f"{gait.period_s:.4f} s"), ("peak torque", f"{found.gait.peak_torque:.2f} N m"),
            ("eq. 68 cost", f"{found.cost:.2f} N^2 m s")]
    rows += [(f"margin: {name}", f"{margin:.4f}") for name, margin in found.margins.items()]
    rows += [(f"|eigenvalues|, {label}", ", ".join(f"{m:.4f}" for m in magnitudes[:4]))
             for label, magnitudes in gait.eigenvalues.items()]
    rows.append(("gait file", str(out)))
    print(f"{search.name}: HZD gait search from the cold start in [optimize]")
    print(_table(rows))
    return 0 if found.success else 1



def cmd_stabilize(args) -> int:
    """An event-based update that stabilises the scenario's HZD gait on the rigid model, and the gait
    file of the stabilised gait."""
    import time

    from bipedsim import runner
    from bipedsim.io.gait_file import write_gait

    scenario = load_scenario(args.scenario, args.set)
    if not args.weight > 0:
        raise InputError(f"--weight {args.weight:g}: expected a positive LQR weight on the update")
    _writable("--out", args.out)
    _writable("--json", args.json)
    start = time.perf_counter()
    update, gait = runner.stabilize(scenario, args.output, args.weight, _workers(args), args.set)
    seconds = time.perf_counter() - start
    write_gait(args.out, gait)
    _write_json(args.json, {"scenario": scenario.name, "gait_file": args.out, "seconds": seconds,
                            "residual": update.closed_loop.residual, **gait.to_json()})
    stable = update.closed_loop.max_abs_eigenvalue < 1
    rows = [("update", f"the end of {update.output} moves by K (x- - x-*) at each footstrike"),
            ("|eigenvalues|, without it (A)", ", ".join(f"{abs(w):.4f}" for w in update.open_loop[:4])),
            ("|eigenvalues|, A + B K", ", ".join(f"{abs(w):.4f}" for w in update.predicted[:4])),
            ("|eigenvalues|, the closed loop", ", ".join(f"{abs(w):.4f}" for w in update.closed_loop.eigenvalues[:4])),
            ("fixed point residual", f"{update.closed_loop.residual:.1e}"),
            ("stable", "yes" if stable else "NO"), ("time", f"{seconds:.1f} s"), ("gait file", args.out)]
    rows += [(f"gain: {name}", f"{gain:+.5f}") for name, gain in zip(update.params["event_gains"], update.gains)]
    print(f"{scenario.name}: event-based update on the hybrid engine (discrete LQR, weight {args.weight:g})")
    print(_table(rows))
    return 0 if stable else 1


def cmd_sweep(args) -> int:
    """One MuJoCo run per value of a scenario key: does each walk and converge, and how fast?"""
    from bipedsim import runner

    load_scenario(args.scenario, args.set)  # a bad scenario fails before any run
    _writable("--json", args.json)
    with _bar(args, len(args.values), "run", f"sweeping {args.key}") as bar:
        batch = _batch(args, bar)
        rows = runner.sweep(args.scenario, args.key, args.values, args.steps, args.set, batch)
    _write_json(args.json, {"scenario": args.scenario, "key": args.key, "steps": args.steps, "rows": rows})
    speeds = [r["mean_speed_mps"] for r in rows]
    walked = all(r["steps_completed"] == args.steps and r["converged"] for r in rows)
    trend = "not monotonic"
    if walked and all(b > a for a, b in zip(speeds, speeds[1:])):
        trend = "increasing"
    elif walked and all(b < a for a, b in zip(speeds, speeds[1:])):
        trend = "decreasing"
    print(f"{args.scenario}: {args.key} swept, {args.steps} steps each in MuJoCo; {_kept(batch)}")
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


def _axis(flag: str, words: list[str]):
    """A basin axis from KEY LO HI N."""
    from bipedsim.runner import Axis

    key, low, high, count = words
    try:
        return Axis(key, float(low), float(high), int(count))
    except ValueError:
        raise InputError(f"{flag} {' '.join(words)}: expected KEY LO HI N, with numbers LO and HI and a whole "
                         "number N") from None


def cmd_basin(args) -> int:
    """The basin of attraction on a 2-D slice of the initial section: a map of where each start ends."""
    from bipedsim import runner
    from bipedsim.io.figures import basin_map

    x, y = _axis("--x", args.x), _axis("--y", args.y)
    _writable("--json", args.json)
    _writable("--out", args.out)
    with _bar(args, x.count * y.count + 1, "run", f"basin of {args.scenario} on {args.engine}") as bar:
        batch = _batch(args, bar)
        result = runner.basin(args.scenario, x, y, args.steps, args.engine, args.set, batch)
    _write_json(args.json, result)
    if args.out:
        basin_map(result, Path(args.out))
    symbols = {"gait": "G", "other attractor": "o", "undecided": "?", "fell": "x"}
    print(f"{result['scenario']}: basin of its gait on {args.engine}, {args.steps} steps from each start; G = back "
          f"on the gait within {runner.RECONVERGENCE_TOLERANCE:g}, o = another attractor, ? = undecided, x = fell; "
          f"{_kept(batch)}")
    width = max(len(f"{v:.4g}") for v in y.values)
    print(f"  {y.key} (rows, top = {y.high:g}) against {x.key} (columns, {x.low:g} to {x.high:g})")
    for j in reversed(range(y.count)):
        cells = "".join(symbols[p["outcome"]] for p in result["points"][j * x.count:(j + 1) * x.count])
        print(f"  {y.values[j]:>{width}.4g}  {cells}")
    print("  " + ", ".join(f"{o}: {n}" for o, n in result["counts"].items()))
    return 0


def cmd_bench(args) -> int:
    """Where a walk's and an analysis's time goes, per scenario, against the issue's targets."""
    from bipedsim import bench

    names = args.scenarios or list(available_scenarios())
    scenarios = [load_scenario(n) for n in names]  # bad names fail before any timing
    _writable("--json", args.json)
    engines = {"none": (), "both": ("hybrid", "mujoco")}.get(args.engine, (args.engine,))
    with _bar(args, len(scenarios) * (1 + len(engines)), "timing", "bench") as bar:
        loops = []
        for scenario in scenarios:
            loops.append(bench.loop_cost(scenario, args.steps, args.repeat).summary())
            bar.update()
        analyses = []
        for scenario in scenarios:
            for engine in engines:
                try:
                    analyses.append(bench.analysis_cost(scenario, engine, _workers(args)).summary())
                except BipedsimError as exc:
                    analyses.append({"scenario": scenario.name, "engine": engine, "error": str(exc)})
                bar.update()
    _write_json(args.json, {"steps": args.steps, "repeat": args.repeat, "loop": loops, "analysis": analyses})
    print(f"MuJoCo loop, {args.steps} steps, fastest of {args.repeat}, microseconds per control tick "
          "(targets: loop without controller <= 1.5 x bare, controller <= 2 x its Pinocchio floor, >= 20 x real time)")
    print(f"  {'scenario':26s} {'bare':>7s} {'loop':>8s} {'no ctrl':>8s} {'ratio':>6s} {'ctrl':>8s} {'floor':>7s} "
          f"{'ratio':>6s} {'x real':>7s}")
    for r in loops:
        floor_ratio = "-" if r["controller_over_floor"] is None else f"{r['controller_over_floor']:.1f}"
        print(f"  {r['scenario']:26s} {r['bare_us']:7.1f} {r['loop_us']:8.1f} {r['loop_without_controller_us']:8.1f} "
              f"{r['loop_without_controller_over_bare']:6.1f} {r['controller_us']:8.1f} {r['floor_us']:7.1f} "
              f"{floor_ratio:>6s} {r['real_time_factor']:7.1f}{'' if r['replay_identical'] else '  (replay differed)'}")
    if analyses:
        print(f"Analyses, {_workers(args)} worker(s) (target: at most 2 x the (n + 1) one-step maps per Newton iteration)")
        print(f"  {'scenario':26s} {'engine':7s} {'seconds':>8s} {'iters':>6s} {'n':>3s} {'map (s)':>8s} {'ratio':>6s}")
        for r in analyses:
            if "error" in r:
                print(f"  {r['scenario']:26s} {r['engine']:7s} failed: {r['error']}")
            else:
                print(f"  {r['scenario']:26s} {r['engine']:7s} {r['seconds']:8.2f} {r['newton_iterations']:6d} "
                      f"{r['dimension']:3d} {r['return_map_s']:8.4f} {r['over_least']:6.2f}")
    return 0


def cmd_stress(args) -> int:
    """One disturbance kind over a range of magnitudes: survived or not, steps to reconverge, the largest
    survived (bisected)."""
    from bipedsim import runner

    scenario = load_scenario(args.scenario, args.set)
    _writable("--json", args.json)
    with _bar(args, 1 + len(args.values) + args.bisections, "run", f"{args.kind} on {scenario.name}") as bar:
        batch = _batch(args, bar)
        result = runner.stress(args.scenario, args.kind, args.values, args.steps, args.set, batch, args.bisections,
                               args.at_step)
    _write_json(args.json, result)
    unit = f" {result['unit']}" if result["unit"] else ""
    when = "from the start" if result["at_step"] is None else \
        f"at step {result['at_step']} ({result['at_distance_m']:.3f} m along the ground)"
    judged = "converged to a gait of its own" if result["at_step"] is None else \
        ("came back to the undisturbed walk's section states (" +
         ("a converged gait)" if result["undisturbed_converged"] else "not yet converged itself)"))
    print(f"{scenario.name}: {args.kind}: {result['what']}, {when}; {result['steps']} steps each; survived = walked "
          f"every step and {judged}, within {runner.RECONVERGENCE_TOLERANCE:g} over the last "
          f"{runner.RECONVERGED_STEPS} steps; {_kept(batch)}")
    lines = [(f"{args.kind} ({result['unit'] or 'fraction'})", "survived  reconverged after  final distance  outcome")]
    for r in result["rows"] + result["bisection"]:
        after = "-" if r["reconverged_after_steps"] is None else f"{r['reconverged_after_steps']} steps"
        distance = "-" if r["final_distance"] is None else f"{r['final_distance']:.2e}"
        outcome = f"fell at step {r['steps_completed']}: {r['fall_reason']}" if r["fell"] else "walked"
        lines.append((f"{r['value']:.4g}", f"{str(r['survived']):>8s}  {after:>17s}  {distance:>14s}  {outcome}"))
    largest = result["largest_survived"]
    if largest is None:
        lines.append(("largest survived", "none: every value failed (try smaller ones)"))
    elif result["first_failed"] is None:
        lines.append(("largest survived", f"at least {largest:.4g}{unit}: no value failed (try larger ones)"))
    else:
        lines.append(("largest survived", f"{largest:.4g}{unit} (first failed: {result['first_failed']:.4g}{unit})"))
    if args.json:
        lines.append(("json", args.json))
    print(_table(lines))
    return 0


def _gait(args, spec: str, steps: int | None, engine: str = "mujoco"):
    """A Gait from a scenario (walked on `engine`) or from a `run --json` file (walked again from its
    scenario and overrides: a run is a function of them; the step records must match the file's)."""
    from bipedsim import runner
    from bipedsim.io.figures import gait_of_run, gait_of_walk

    overrides, recorded = list(args.set), None
    if spec.endswith(".json"):
        if overrides:
            raise InputError(f"--set: {spec} is a run file, walked again with its own overrides; --set applies to "
                             "scenarios")
        try:
            run_file = json.loads(Path(spec).read_text())
            name, overrides, steps = run_file["scenario"], run_file["overrides"], run_file["steps_requested"]
            recorded = [s["pre_impact"] for s in run_file["steps"]]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise InputError(f"{spec}: expected the JSON of `bipedsim run --json` (with 'scenario', 'overrides', "
                             f"'steps_requested', 'steps'): {exc!r}") from exc
        if engine != "mujoco":
            raise InputError(f"{spec}: a run file is a MuJoCo run; --engine {engine} applies to scenarios")
    else:
        name = spec
    scenario = load_scenario(name, overrides)
    label = f"{scenario.name} ({engine})" if not recorded else f"{Path(spec).name} ({scenario.name})"
    if engine == "hybrid":
        built, model, walked, fell = runner.hybrid_walk(scenario, steps)
        return built, gait_of_walk(model, walked, label, fell)
    with _bar(args, steps or scenario.steps, "step", f"walking {scenario.name}") as bar:
        report = runner.run(scenario, steps, record_every=_record_every(scenario), progress=_steps_progress(bar))
    if recorded is not None:
        if [s["pre_impact"] for s in report.summary()["steps"]] != recorded:
            raise InputError(f"{spec}: its step records differ from a new run of '{scenario.name}' with its "
                             f"overrides (a different scenario file or bipedsim version?)")
    return report.setup, gait_of_run(report.setup.simulation(disturbed=True), report.result, label)


def cmd_report(args) -> int:
    """Figures of one gait: phase portraits, eigenvalues, convergence, contact forces, torque use."""
    from bipedsim import runner
    from bipedsim.io import figures

    out = Path(args.out)
    _writable("--out", str(out / "phase_portraits.png"))
    built, gait = _gait(args, args.run, args.steps)
    title = gait.label
    try:
        with _bar(args, None, "map", f"{args.engine}: fixed point") as bar:
            analysis = runner.analyze(built.scenario, args.engine, progress=bar.update, workers=_workers(args))
        gait.fixed_point = analysis.fixed_point.x
        eigenvalues = analysis.fixed_point.eigenvalues
    except FixedPointError as exc:
        print(f"{built.scenario.name} ({args.engine}): no fixed point, so no eigenvalue figure: {exc}", file=sys.stderr)
        eigenvalues = None
    written = [figures.phase_portraits([gait], out / "phase_portraits.png", title),
               figures.convergence_plot([gait], out / "convergence.png", title),
               figures.contact_plot([gait], out / "contact_forces.png", title),
               figures.torque_plot([gait], out / "torque_use.png", title)]
    if eigenvalues is not None:
        written.insert(1, figures.eigenvalue_plot(eigenvalues, out / "eigenvalues.png",
                                                  f"{title}\nPoincare eigenvalues, {args.engine} engine"))
    print(f"{title}: {len(gait.pre_impact)} steps" + (f", fell: {gait.fell}" if gait.fell else "")
          + (f"; fixed point and eigenvalues on the {args.engine} engine" if eigenvalues is not None else ""))
    rows = []
    if eigenvalues is not None and len(gait.pre_impact):
        offset = gait.pre_impact[-1] - gait.fixed_point
        worst = int(np.argmax(np.abs(offset)))
        rows += [("max |eigenvalue|", f"{np.abs(eigenvalues).max():.4f}"),
                 ("last step - fixed point", f"{abs(offset[worst]):.2e} at most ({gait.names[worst]})")]
    print(_table(rows + [("figure", str(path)) for path in written]))
    return 1 if gait.fell else 0


def cmd_compare(args) -> int:
    """Two gaits side by side: a table and overlaid phase portraits."""
    _writable("--out", args.out)
    gaits = [_gait(args, spec, args.steps, engine)[1] for spec, engine in ((args.a, args.engine_a), (args.b, args.engine_b))]
    if gaits[0].names != gaits[1].names:
        raise InputError(f"compare {args.a} {args.b}: their robots have different section coordinates "
                         f"({', '.join(gaits[0].names)} against {', '.join(gaits[1].names)})")
    tail = args.tail
    rows = [("", "  ".join(f"{g.label:>28s}" for g in gaits))]

    def row(label: str, values: list[float | None], digits: int = 5) -> tuple[str, str]:
        return label, "  ".join(f"{'-':>28s}" if x is None or not math.isfinite(x) else f"{x:28.{digits}f}" for x in values)

    def mean(g, values) -> float | None:
        return float(np.mean(values[-tail:])) if len(values) else None

    rows.append(("steps walked", "  ".join(f"{len(g.pre_impact):>28d}" for g in gaits)))
    rows.append(("fell", "  ".join(f"{(g.fell or 'no')[:28]:>28s}" for g in gaits)))
    for i, name in enumerate(gaits[0].names):
        rows.append(row(f"pre-impact {name}", [float(g.pre_impact[-1, i]) if len(g.pre_impact) else None for g in gaits]))
    rows.append(row(f"mean period (last {tail}), s", [mean(g, g.periods) for g in gaits]))
    rows.append(("last step change (max norm)", "  ".join(
        f"{np.abs(g.pre_impact[-1] - g.pre_impact[-2]).max():28.2e}" if len(g.pre_impact) > 1 else f"{'-':>28s}"
        for g in gaits)))
    rows.append(row("min normal force, N", [float(g.min_normal_force.min()) if len(g.min_normal_force) else None
                                          for g in gaits], 3))
    rows.append(row("max friction use", [float(g.max_friction_ratio.max() / g.friction) if len(g.max_friction_ratio)
                                         else None for g in gaits], 4))
    if len(gaits[0].pre_impact) and len(gaits[1].pre_impact):
        a, b = gaits[0].pre_impact[-1], gaits[1].pre_impact[-1]
        rows.append(("B - A, last pre-impact", ", ".join(f"{n} {y - x:+.2e}" for n, x, y in zip(gaits[0].names, a, b))))
    from bipedsim.io.figures import phase_portraits

    phase_portraits(gaits, Path(args.out), f"{gaits[0].label} vs {gaits[1].label}", last=tail)
    rows.append(("figure", args.out))
    print(_table(rows))
    return 1 if any(g.fell for g in gaits) else 0


def cmd_phase(args) -> int:
    """Sagittal phase portraits of several scenarios on both engines, overlaid (tutorial Fig. 16)."""
    from bipedsim import runner
    from bipedsim.io import figures

    _writable("--out", args.out)
    curves, robots, rows, fell = [], [], [("walk", "steps, fell, mean period of the last ones")], False
    for name in args.scenarios:
        scenario = load_scenario(name, list(args.set))
        for engine in ("hybrid", "mujoco") if args.engine == "both" else (args.engine,):
            if engine == "hybrid":
                built, model, walked, why = runner.hybrid_walk(scenario, args.steps)
                tail = walked[-args.tail:]
                states = figures.walk_states(model, tail, first=len(walked) - len(tail))[0]
                periods = [s.duration for s in walked]
            else:
                with _bar(args, args.steps or scenario.steps, "step", f"walking {scenario.name}") as bar:
                    report = runner.run(scenario, args.steps, record_every=_record_every(scenario),
                                        progress=_steps_progress(bar))
                built, result = report.setup, report.result
                states = figures.run_states(built.simulation(disturbed=True), result)[0][-args.tail:]
                periods, why = [r.period for r in result.steps], result.fall_reason if result.fell else None
            label = f"{scenario.name} ({engine})"
            curves.append((label, "-" if engine == "hybrid" else "--", states))
            robots.append(built.robot)
            fell = fell or why is not None
            rows.append((label, f"{len(periods)} steps, " + (f"fell: {why}" if why else "walked") +
                         (f", {np.mean(periods[-args.tail:]):.4f} s" if periods else "")))
    figures.sagittal_portraits(curves, robots, Path(args.out),
                               f"sagittal phase portraits, last {args.tail} steps: stance and swing legs from the vertical")
    rows.append(("figure", args.out))
    print(_table(rows))
    return 1 if fell else 0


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
    with _bar(args, 1 + len(footprint.ENERGY_SCALES), "part", "SHS orbits and MuJoCo walks") as bar:
        result = footprint.footprints(runner.setup(scenario), args.steps, progress=bar.update)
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
    parser = argparse.ArgumentParser(prog="bipedsim", description=" ".join(__doc__.split("\n\n")[0].split()))
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="print every scenario with its robot, controller and a one-line description"
                   ).set_defaults(func=cmd_list)

    model = sub.add_parser("model", help="describe a robot model: source, sizes, contacts, domains, section, "
                                         "limits, MuJoCo vs Pinocchio discrepancy")
    model.add_argument("name", help="model folder in models/")
    model.add_argument("--json", metavar="FILE", help="write the description as JSON to FILE")
    model.set_defaults(func=cmd_model)

    def scenario_args(p, json_help: str):
        p.add_argument("scenario", help="scenario name (scenarios/NAME.toml) or path to a .toml file")
        scenario_overrides(p)
        p.add_argument("--json", metavar="FILE", help=json_help)
        quiet(p)

    def scenario_overrides(p):
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override a scenario value by its dotted key, in the key's unit, e.g. "
                            "scene.slope_deg=4.0 (degrees); repeatable")

    def quiet(p):
        p.add_argument("--quiet", action="store_true", help="no progress bar (there is none when stderr is not a terminal)")

    def batch_options(p):
        p.add_argument("--workers", type=int, help="local processes running the walks (default: one per core)")
        p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="run the walks on this Dask distributed scheduler's cluster instead of local processes")
        p.add_argument("--cache", default=str(DEFAULT_CACHE), metavar="DIR",
                       help="keep each finished walk here, keyed by the scenario's files, the overrides and the code, "
                            f"and read it back instead of walking again: a batch resumes (default: {DEFAULT_CACHE})")
        p.add_argument("--no-cache", action="store_true", help="keep nothing and read nothing back: walk every run")

    def jacobian_workers(p):
        p.add_argument("--workers", type=int, help="processes computing the finite-difference Jacobians' columns "
                                                   "(default: one per core; the result does not depend on it)")

    steps_help = "steps to walk (default: the scenario's)"
    from bipedsim.io.recording import RECORD_RATE_HZ

    record_help = f"write a rerun recording to FILE.rrd ({RECORD_RATE_HZ:g} frames per simulated second)"
    run = sub.add_parser("run", help="simulate a scenario in MuJoCo")
    scenario_args(run, "write the summary and the step records as JSON to FILE")
    run.add_argument("--steps", type=int, help=steps_help)
    run.add_argument("--record", metavar="FILE.rrd", help=record_help)
    run.set_defaults(func=cmd_run)

    analyze = sub.add_parser("analyze", help="find the periodic gait and its Poincare eigenvalues")
    scenario_args(analyze, "write the fixed point, eigenvalues, period (s) and margins as JSON to FILE "
                           "(on failure: the error)")
    analyze.add_argument("--engine", choices=("hybrid", "mujoco", "both"), default="hybrid",
                         help="hybrid: rigid-contact model; mujoco: the MuJoCo loop; both: side by side (default: hybrid)")
    analyze.add_argument("--record", metavar="FILE.rrd", help="write one step of the orbit through the fixed point "
                         "and the eigenvalues against the unit circle to FILE.rrd (with --engine both: FILE-hybrid.rrd "
                         "and FILE-mujoco.rrd)")
    analyze.add_argument("--continue", dest="continue_", nargs=4, metavar=("KEY", "FROM", "TO", "N"),
                         help="follow the fixed point along the dotted scenario key KEY over N values from FROM to "
                              "TO (in the key's unit), each Newton solve started from the last two fixed points; "
                              "prints and writes (--json) the parameter, fixed point, eigenvalues and stability, and "
                              "where the branch changes stability (period doubling, fold, Neimark-Sacker)")
    jacobian_workers(analyze)
    analyze.set_defaults(func=cmd_analyze)

    optimize = sub.add_parser("optimize", help="search a periodic HZD gait from the scenario's cold start "
                                               "([optimize]) and write the gait file its controller.gait loads")
    scenario_args(optimize, "write the gait and the search's numbers as JSON to FILE")
    optimize.add_argument("--out", metavar="FILE.json", help="where the gait goes (default: the file the scenario's "
                                                             "controller.gait names)")
    optimize.add_argument("--max-eigenvalue", type=float, metavar="R",
                          help="also bound the restricted Poincare map's spectral radius by R (an eigenvalue magnitude, no "
                               "unit; default: the scenario's optimize.max_eigenvalue; none when that is 0)")
    optimize.add_argument("--minimize-cost", action="store_true",
                          help="after the search, minimise eq. 68 (squared torque per step length) under every "
                               "constraint with scipy's trust-constr (minutes more; on the five-link biped it has not "
                               "improved on the search's gait, which is then kept)")
    jacobian_workers(optimize)
    optimize.set_defaults(func=cmd_optimize)
    stabilize = sub.add_parser("stabilize", help="design an event-based update that stabilises the scenario's HZD "
                                                 "gait (discrete LQR on the rigid model) and write the stabilised gait")
    scenario_args(stabilize, "write the gait, its eigenvalues and gains as JSON to FILE")
    stabilize.add_argument("--output", required=True, metavar="NAME",
                           help="the HZD output whose end of step the update moves (one of the gait's outputs)")
    stabilize.add_argument("--weight", type=float, default=1.0, metavar="R",
                           help="LQR weight R on the update (rad) against Q = I on the section coordinates (rad and rad/s); "
                                "a pure number, no unit of its own (default 1)")
    stabilize.add_argument("--out", required=True, metavar="FILE.json", help="where the stabilised gait goes")
    jacobian_workers(stabilize)
    stabilize.set_defaults(func=cmd_stabilize)

    report = sub.add_parser("report", help="PNG figures of a gait: phase portraits with the fixed point, Poincare "
                                           "eigenvalues, convergence, contact forces, torque use")
    report.add_argument("run", metavar="RUN.json|SCENARIO",
                        help="a `run --json` file (walked again from its scenario and overrides, checked against "
                             "the file) or a scenario")
    report.add_argument("--out", required=True, metavar="DIR", help="directory for the PNG files")
    report.add_argument("--steps", type=int, help=steps_help + "; a run file is walked for its own steps")
    report.add_argument("--engine", choices=("mujoco", "hybrid"), default="mujoco",
                        help="engine whose fixed point and eigenvalues are drawn (default: mujoco, the run's own)")
    scenario_overrides(report)
    quiet(report)
    jacobian_workers(report)
    report.set_defaults(func=cmd_report)

    compare = sub.add_parser("compare", help="two runs, two engines or two scenarios side by side: a table and "
                                             "overlaid phase portraits")
    compare.add_argument("a", metavar="A", help="a `run --json` file or a scenario")
    compare.add_argument("b", metavar="B", help="a `run --json` file or a scenario")
    compare.add_argument("--engine-a", choices=("mujoco", "hybrid"), default="mujoco",
                         help="engine that walks A when it is a scenario (default: mujoco)")
    compare.add_argument("--engine-b", choices=("mujoco", "hybrid"), default="mujoco",
                         help="engine that walks B when it is a scenario (default: mujoco)")
    compare.add_argument("--out", required=True, metavar="FILE.png", help="the overlaid phase portraits")
    compare.add_argument("--steps", type=int, help=steps_help + "; a run file is walked for its own steps")
    compare.add_argument("--tail", type=int, default=10, help="steps drawn and averaged at the end of each walk "
                                                               "(default: 10)")
    scenario_overrides(compare)
    quiet(compare)
    compare.set_defaults(func=cmd_compare)

    phase = sub.add_parser("phase", help="sagittal phase portraits of scenarios on both engines, overlaid "
                                         "(tutorial Fig. 16): each leg's angle from the vertical against its rate")
    phase.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenarios to walk (e.g. a 2D one and its 3D "
                                                                         "counterpart)")
    phase.add_argument("--out", required=True, metavar="FILE.png", help="the figure")
    phase.add_argument("--engine", choices=("both", "hybrid", "mujoco"), default="both",
                       help="engines that walk each scenario (default: both)")
    phase.add_argument("--steps", type=int, help=steps_help)
    phase.add_argument("--tail", type=int, default=10, help="steps drawn at the end of each walk (default: 10)")
    scenario_overrides(phase)
    quiet(phase)
    phase.set_defaults(func=cmd_phase)

    prints = sub.add_parser("footprint", help="hip and COM footprints of an SHS scenario beside its SHS ally "
                                              "(Razavi et al. 2017, Figs. 18-19)")
    scenario_args(prints, "write the paths (m), energies (J/kg) and means (m) as JSON to FILE")
    prints.add_argument("--out", required=True, metavar="FILE.png", help="the figure (png, svg or pdf)")
    prints.add_argument("--steps", type=int, default=40, help="steps of each MuJoCo walk (default: 40)")
    prints.set_defaults(func=cmd_footprint)

    sweep = sub.add_parser("sweep", help="walk a scenario once per value of one of its keys (e.g. a speed sweep)")
    sweep.add_argument("scenario", help="scenario name (scenarios/NAME.toml) or path to a .toml file")
    sweep.add_argument("key", help="dotted key to sweep, e.g. controller.params.pitch (rad)")
    sweep.add_argument("values", nargs="+", help="its values, in the key's unit (read as TOML, like --set)")
    scenario_overrides(sweep)
    sweep.add_argument("--steps", type=int, default=100, help="steps of each run (default: 100)")
    batch_options(sweep)
    sweep.add_argument("--json", metavar="FILE", help="write the rows (speeds m/s, lengths m, periods s) as JSON to FILE")
    quiet(sweep)
    sweep.set_defaults(func=cmd_sweep)

    basin = sub.add_parser("basin", help="the basin of attraction on a 2-D slice of the initial section: which "
                                         "starts come back to the gait, fall, or end on another attractor")
    basin.add_argument("scenario", help="scenario name (scenarios/NAME.toml) or path to a .toml file")
    for axis in ("x", "y"):
        basin.add_argument(f"--{axis}", nargs=4, required=True, metavar=("KEY", "LO", "HI", "N"),
                           help=f"the {axis} axis: initial_state.offset.NAME or initial_state.coordinates.NAME (a "
                                "section coordinate, rad or rad/s) from LO to HI in N values")
    basin.add_argument("--engine", choices=("mujoco", "hybrid"), default="mujoco", help="engine (default: mujoco)")
    basin.add_argument("--steps", type=int, default=40, help="steps walked from each start (default: 40)")
    basin.add_argument("--out", metavar="FILE.png", help="draw the map (png, svg or pdf)")
    batch_options(basin)
    scenario_overrides(basin)
    basin.add_argument("--json", metavar="FILE", help="write the grid, the gait and every start's outcome as JSON")
    quiet(basin)
    basin.set_defaults(func=cmd_basin)

    bench = sub.add_parser("bench", help="where a walk's and an analysis's time goes: bare MuJoCo, the loop with "
                                         "and without its controller, the controller's Pinocchio floor, analyses")
    bench.add_argument("scenarios", nargs="*", help="scenario names (default: every scenario)")
    bench.add_argument("--steps", type=int, default=40, help="steps of each timed walk (default: 40)")
    bench.add_argument("--repeat", type=int, default=2,
                       help="walks of --steps steps timed each way; the fastest is kept (default: 2)")
    bench.add_argument("--engine", choices=("hybrid", "mujoco", "both", "none"), default="hybrid",
                       help="the engine whose analysis is timed, or none (default: hybrid)")
    jacobian_workers(bench)
    bench.add_argument("--json", metavar="FILE", help="write both tables (microseconds per tick, seconds) as JSON")
    quiet(bench)
    bench.set_defaults(func=cmd_bench)

    stress = sub.add_parser("stress", help="one disturbance kind over a range of magnitudes: survival, steps to "
                                           "reconverge, the largest survived (bisected)")
    stress.add_argument("scenario", help="scenario name (scenarios/NAME.toml) or path to a .toml file")
    stress.add_argument("kind", choices=tuple(STRESS_KINDS), metavar="KIND",
                        help="; ".join(f"{k}: {v.doc} ({v.unit or 'fraction'})" for k, v in STRESS_KINDS.items()))
    stress.add_argument("--values", type=float, nargs="+", required=True, metavar="X",
                        help="magnitudes to try, in the kind's unit (pushes: impulses, the force is impulse / "
                             "disturbances.push.duration_s)")
    stress.add_argument("--at-step", type=int, default=100,
                        help="the step (counted in steps from 1) a disturbance that is not from the start acts in (default: 100)")
    stress.add_argument("--steps", type=int, help="steps of each run (default: --at-step + 50)")
    stress.add_argument("--bisections", type=int, default=4,
                        help="bisection steps of the largest survived magnitude between the last survived and "
                             "the first failed value (default: 4)")
    batch_options(stress)
    scenario_overrides(stress)
    stress.add_argument("--json", metavar="FILE", help="write the rows (magnitudes in the kind's unit) and the largest survived as JSON")
    quiet(stress)
    stress.set_defaults(func=cmd_stress)

    table = sub.add_parser("shs-table", help="the symmetric-hybrid-system table of Razavi et al. 2017 (Example 26)")
    table.add_argument("--json", metavar="FILE", help="write the rows as a JSON list to FILE")
    table.set_defaults(func=cmd_shs_table)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "steps", None) is not None and args.steps < 1:
        print("bipedsim: error: --steps: expected a positive number of steps", file=sys.stderr)
        return 2
    if getattr(args, "at_step", None) is not None and args.at_step < 1:
        print("bipedsim: error: --at-step: expected a positive step", file=sys.stderr)
        return 2
    if getattr(args, "repeat", None) is not None and args.repeat < 1:
        print("bipedsim: error: --repeat: expected at least 1 timing", file=sys.stderr)
        return 2
    if getattr(args, "tail", None) is not None and args.tail < 2:
        print("bipedsim: error: --tail: expected at least 2 steps", file=sys.stderr)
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
    except KeyboardInterrupt:  # `run` ends its walk itself; this is any other command, between its walks
        kept = " (a sweep, stress test or basin keeps its finished walks in --cache: run it again to resume)" \
            if getattr(args, "cache", None) and not args.no_cache else ""
        print(f"bipedsim: interrupted (SIGINT){kept}", file=sys.stderr)
        return 128 + signal.SIGINT
    except BrokenPipeError:  # output piped into a command that stopped reading (e.g. head)
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
