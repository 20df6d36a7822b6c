"""From a scenario to results: build the robot, ground, controller and engines; run, judge, analyze.

A run is a pure function of (scenario, overrides): nothing here reads global state or randomness, so
sweeps can farm runs out to worker processes.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from bipedsim import ROOT
from bipedsim.analysis.event_update import EventUpdate, design_event_update
from bipedsim.analysis.hzd_gait import DesignedGait, GaitDesign, GaitProblem, design_gait
from bipedsim.analysis.poincare import FixedPoint, find_fixed_point
from bipedsim.analysis.verdict import MAX_PERIOD, Verdict, judge, repeat_period
from bipedsim.batch import Batch
from bipedsim.engines.hybrid import ANALYSIS_TOLERANCE, WALKING_TOLERANCE, HybridModel, HybridStep
from bipedsim.engines.mujoco import RunResult, Simulation, StepRecord, StopRules
from bipedsim.engines.mujoco.disturbances import Disturbances
from bipedsim.engines.mujoco.records import Event, domain_durations, domain_shares
from bipedsim.errors import Fall, FixedPointError, InputError
from bipedsim.io.gait_file import GaitFile, read_gait
from bipedsim.model.robot import Robot, load_robot
from bipedsim.model.terrain import Ground
from bipedsim.numerics import newton
from bipedsim.scenario import GaitSearch, Scenario, load_scenario
from controllers import CONTROLLERS, Controller

@dataclass
class Setup:
    """Everything a scenario builds."""

    scenario: Scenario
    robot: Robot
    ground: Ground
    controller: Controller

    def simulation(self, disturbed: bool = False) -> Simulation:
        """The MuJoCo loop; with the scenario's disturbances when `disturbed` (a run, not an analysis)."""
        s = self.scenario
        ground = replace(self.ground, terrain=s.disturbances.terrain) if disturbed else self.ground
        return Simulation(self.robot, ground, self.controller, control_period=s.control_period_s,
                          timestep=s.timestep_s, stop=StopRules(s.min_hip_height_m, s.max_step_duration_s, s.max_torso_tilt_rad,
                                                             s.max_torque_Nm or math.inf),
                          align_impacts=s.align_impacts, section=s.section or None,
                          disturbances=s.disturbances if disturbed else Disturbances())

    def hybrid(self, tolerance: float = ANALYSIS_TOLERANCE, disturbed: bool = False) -> HybridModel:
        """The rigid model; when `disturbed` (a walk, not an analysis), on the scenario's step up or down
        (the one disturbance it expresses: a rough heightfield is an input error here)."""
        s = self.scenario
        ground, terrain = self.ground, s.disturbances.terrain
        if disturbed and terrain is not None:
            if terrain.rms_m:
                raise InputError(f"{s.source}: key 'disturbances.terrain.rms_m': the hybrid (rigid) model walks on "
                                 "a plane or a step, not on rough ground; expected 0 for a hybrid walk")
            ground = replace(ground, terrain=terrain)
        return HybridModel(self.robot, ground, self.controller, max_step_duration=s.max_step_duration_s,
                           min_hip_height=s.min_hip_height_m, section=s.section or None, tolerance=tolerance)

    def initial_state(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """(q, v, pre_impact): the scenario's initial state with the left foot at the origin, its
        velocities consistent with the contacts of the domain it is in."""
        x = np.array([self.scenario.initial_coordinates[n] for n in self.robot.section_names])
        pre_impact = self.scenario.initial_section == "pre_impact"
        domain = self.robot.relabeling_domain if pre_impact else self.robot.first_domain
        return *self.hybrid().dynamics.section_state(x, domain.constraints, self.scenario.initial_frame), pre_impact


def setup(scenario: Scenario) -> Setup:
    robot = load_robot(scenario.robot)
    controller = CONTROLLERS[scenario.controller](robot, scenario.controller_params)
    ground = Ground(slope=math.radians(scenario.slope_deg), friction=scenario.friction)
    return Setup(scenario, robot, ground, controller)


@dataclass
class RunReport:
    """A MuJoCo run and its verdict, with the scenario that produced it."""

    setup: Setup
    result: RunResult
    verdict: Verdict
    steps_requested: int

    def summary(self) -> dict:
        """The JSON summary of `bipedsim run` (keys documented in README.md)."""
        s, steps, names = self.setup.scenario, self.result.steps, self.setup.robot.section_names
        tail = steps[-s.window:]
        events = [[e for e in self.result.events if e.step == r.index] for r in steps]
        durations = [domain_durations(r.time - r.period, e) for r, e in zip(steps, events)]
        actuators, limits = self.setup.robot.torque_limits()
        peaks = np.max([r.peak_torques for r in steps], axis=0) if steps else None

        def mean(attr: str) -> float | None:
            return float(np.mean([getattr(r, attr) for r in tail])) if tail else None

        return {
            "scenario": s.name,
            "robot": s.robot,
            "controller": s.controller,
            "slope_deg": s.slope_deg,
            "disturbances": {k: v for k, v in dataclasses.asdict(s.disturbances).items() if v is not None},
            "steps_requested": self.steps_requested,
            "steps_completed": len(steps),
            "fell": self.result.fell,
            "fall_reason": self.result.fall_reason,
            "fall_time_s": self.result.fall_time,
            "converged": self.verdict.converged,
            "period": self.verdict.period,
            "poincare_residual": _finite_or_none(self.verdict.residual),
            "convergence_tolerance": s.tolerance,
            "convergence_window": s.window,
            "mean_speed_mps": mean("speed"),
            "mean_step_length_m": mean("step_length"),
            "mean_step_width_m": mean("step_width"),
            "mean_period_s": mean("period"),
            "min_normal_force_N": min((r.min_normal_force for r in steps), default=None),
            "max_friction_ratio": max((r.max_friction_ratio for r in steps), default=None),
            "friction_coefficient": s.friction,
            "peak_torque_Nm": float(peaks.max()) if steps else None,
            "peak_torque_by_actuator_Nm": dict(zip(actuators, map(float, peaks))) if steps else None,
            "peak_torque_of_limit": {a: float(p / l) for a, p, l in zip(actuators, peaks, limits) if np.isfinite(l)}
            if steps else None,
            "scuffing_exemption": self.setup.robot.scuffing_exemption,
            "min_swing_clearance_m": _finite_or_none(min((r.swing_clearance for r in steps), default=math.nan)),
            "swing_scuffs": sum(r.swing_scuffs for r in steps),
            "last_pre_impact": dict(zip(names, map(float, steps[-1].pre_impact))) if steps else None,
            "domain_shares": domain_shares(durations[-len(tail):]) if tail else None,
            "sim_time_s": self.result.sim_time,
            "wall_time_s": self.result.wall_time,
            "steps": [_step_dict(r, e, d, names) for r, e, d in zip(steps, events, durations)],
        }


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _event_dict(e: Event, names: tuple[str, ...]) -> dict:
    return {"kind": e.kind, "what": e.what, "time_s": e.time, "guard_of": e.guard_of, "scuff": e.scuff,
            "state": dict(zip(names, map(float, e.state)))}


def _step_dict(r: StepRecord, events: list[Event], domains: dict[str, float], names: tuple[str, ...]) -> dict:
    return {
        "index": r.index, "stance": r.stance, "time_s": r.time,
        "pre_impact": dict(zip(names, map(float, r.pre_impact))),
        "post_impact": {n: _finite_or_none(float(x)) for n, x in zip(names, r.post_impact)},
        "period_s": r.period, "step_length_m": r.step_length, "step_width_m": r.step_width,
        "speed_mps": r.speed, "min_normal_force_N": r.min_normal_force,
        "max_friction_ratio": r.max_friction_ratio, "peak_torque_Nm": float(r.peak_torques.max(initial=0.0)),
        "energy_J": r.energy, "double_support_s": _finite_or_none(r.double_support),
        "swing_clearance_m": _finite_or_none(r.swing_clearance), "swing_scuffs": r.swing_scuffs,
        "heading_rad": r.heading, "domains_s": domains,
        "events": [_event_dict(e, names) for e in events],
    }


def run(scenario: Scenario, steps: int | None = None, record_every: int = 0,
        progress: Callable[[int], None] | None = None, interrupted: Callable[[], str | None] | None = None) -> RunReport:
    """Walk the scenario in MuJoCo for `steps` (default: the scenario's) and judge the result; `interrupted`
    as `Simulation.run`'s."""
    built = setup(scenario)
    n = steps or scenario.steps
    q, v, pre_impact = built.initial_state()
    result = built.simulation(disturbed=True).run(q, v, n, pre_impact=pre_impact, record_every=record_every,
                                                  progress=progress, interrupted=interrupted)
    return RunReport(built, result, judge(result.steps, result.fell, scenario.tolerance, scenario.window), n)


@dataclass
class Analysis:
    """A fixed point of one engine's return map on its section (a domain's guard: the pre-event state)."""

    engine: str
    setup: Setup
    fixed_point: FixedPoint
    post_impact: np.ndarray | None
    period: float
    section: str
    seeded_by: str
    margins: dict[str, float] | None = None
    violations: list[str] | None = None
    domain_shares: dict[str, float] | None = None

    def summary(self) -> dict:
        """The JSON of `bipedsim analyze` (keys documented in README.md)."""
        names = self.setup.robot.section_names
        fp = self.fixed_point
        out = {
            "scenario": self.setup.scenario.name,
            "engine": self.engine,
            "section": "pre_impact" if self.section == self.setup.robot.relabeling_domain.name else "pre_event",
            "fixed_point": dict(zip(names, map(float, fp.x))),
            "neutral_coordinates": [names[i] for i in fp.neutral],
            "eigenvalues": [[float(w.real), float(w.imag)] for w in fp.eigenvalues],
            "eigenvalue_magnitudes": [float(abs(w)) for w in fp.eigenvalues],
            "max_abs_eigenvalue": fp.max_abs_eigenvalue,
            "stable": fp.max_abs_eigenvalue < 1.0,
            "residual": fp.residual,
            "newton_iterations": fp.iterations,
            "newton_seed": self.seeded_by,
            "section_domain": self.section,
            "jacobian_step": self.setup.scenario.jacobian_step[self.engine],
            "period_s": self.period,
            "domain_shares": self.domain_shares,
        }
        if self.post_impact is not None:
            out["fixed_point_post_impact"] = dict(zip(names, map(float, self.post_impact)))
        if self.margins is not None:
            out["admissibility_margins"] = self.margins
            out["violations"] = self.violations
        return out


def _newton_seed(robot: Robot, x: np.ndarray) -> np.ndarray:
    """Section coordinates with the neutral ones (a free heading) at 0: on flat ground every heading is
    equivalent; on a slope 0 is downhill, the heading from which a gait turns only at second order, so
    that the heading is neutral there."""
    x = x.copy()
    x[list(robot.neutral_section_index)] = 0.0
    return x


def difference(a: dict, b: dict) -> dict:
    """a - b for two analysis summaries: fixed point by coordinate, eigenvalue magnitudes (as many as
    both have), period."""
    return {
        "fixed_point": {n: a["fixed_point"][n] - b["fixed_point"][n] for n in a["fixed_point"]},
        "eigenvalue_magnitudes": [x - y for x, y in zip(a["eigenvalue_magnitudes"], b["eigenvalue_magnitudes"])],
        "period_s": a["period_s"] - b["period_s"],
    }


RESET_CONDITION_LIMIT = 1e4
"""Largest condition number of the reset's Jacobian at which a post-impact initial state is mapped back
through it: past this the preimage is meaningless (atrias8-shs's designed start has 3e6, a preimage
with rates of 700 rad/s) and the state is carried to the section by the flow instead."""


def _section_seed(built: Setup, engine: str) -> tuple[np.ndarray, str]:
    """Newton's starting point on `engine`, the scenario's initial state projected onto the section,
    and how it was projected (for the analysis summary).

    - A state given on the section (pre-impact, with the footstrike as the section) is used as it is.
    - A post-impact one is mapped back through the section's reset: the x for which the rigid impact
      map Delta(x) is the initial state, by Newton's method (no flow: nothing can fall), where Delta is
      well-conditioned there (RESET_CONDITION_LIMIT).
    - Otherwise the walker walks on to its first crossing of the section on `engine`: at most one step.
    - With `analysis.warmup_steps` = n > 0 it walks n steps instead; that helps where the orbit is
      stable and the initial state far from it, and is never needed to find an unstable orbit.

    Raises:
        FixedPointError: the walk fell, or crossed no section.
    """
    q, v, pre_impact = built.initial_state()
    robot, n, section = built.robot, built.scenario.warmup_steps, built.scenario.section
    on_footstrike_section = section in ("", robot.relabeling_domain.name)
    if n == 0 and pre_impact and on_footstrike_section:
        return robot.section_coordinates(q, v), "the initial state (on the section)"
    if n == 0 and not pre_impact and on_footstrike_section:
        model, x_plus = built.hybrid(), robot.section_coordinates(q, v)
        try:
            preimage = newton(lambda x: model.post_impact(x) - x_plus, x_plus, tol=1e-12, step=1e-7, halvings=10,
                              final_jacobian=True, error=FixedPointError, what="inverting the footstrike's reset")
            if np.linalg.cond(preimage.jacobian) <= RESET_CONDITION_LIMIT:
                return preimage.x, "the initial state through the inverse of the footstrike's reset"
        except FixedPointError:
            pass  # not invertible there: carried along the flow below
    n_walk = max(n, 1)
    what = f"walked {n_walk} step{'s' * (n_walk > 1)} from the initial state"
    if engine == "hybrid":
        walker = built.hybrid(WALKING_TOLERANCE)
        try:
            if pre_impact:
                q, v, _ = walker.reset(robot.relabeling_domain, q, v)
            step = walker.walk(q, v, n_walk)[-1]
        except Fall as fall:
            raise FixedPointError(f"the hybrid walker fell as it {what} to seed Newton's method: {fall}") from fall
        return robot.section_coordinates(step.q_minus, step.v_minus), what
    sim = built.simulation()
    walk = sim.run(q, v, n_walk, pre_impact=pre_impact)
    if walk.fell:
        raise FixedPointError(f"the MuJoCo walker fell as it {what} to seed Newton's method: {walk.fall_reason}")
    crossings = [e.state for e in walk.events if e.guard_of == sim.section.name]
    if not crossings:
        raise FixedPointError(f"the MuJoCo walker {what} and crossed no guard of the section domain '{sim.section.name}'")
    return crossings[-1], what


def analyze(scenario: Scenario, engine: str, progress: Callable[[], None] | None = None,
            seed: np.ndarray | None = None, workers: int = 1) -> Analysis:
    """Find the period-one gait of the scenario on `engine` ('hybrid' or 'mujoco') and linearize it, on
    the guard of the scenario's section domain (`analysis.section`; default: the footstrike).

    Newton's method (at ANALYSIS_TOLERANCE on the hybrid engine) starts from `seed` (section
    coordinates), or else from the scenario's initial state carried to the section
    (`_section_seed`): it needs no stable walk, and finds unstable orbits. The Jacobians' maps run in
    `workers` processes; the result does not depend on their number. `progress` is called after the
    walk to the section and after each return-map evaluation.

    Raises:
        FixedPointError: Newton's method failed (the message says where and why).
    """
    built = setup(scenario)
    robot = built.robot
    tick = progress or (lambda: None)
    if seed is None:
        seed, seeded_by = _section_seed(built, engine)
    else:
        seeded_by = "given (continuation: from the fixed points found before)"
    x0 = _newton_seed(robot, np.asarray(seed, dtype=float))
    tick()
    if engine == "hybrid":
        model = built.hybrid()
        # A rigid footstrike cannot turn a walker with a free heading that is not turning: the heading
        # is neutral (its eigenvalue 1 is left out).
        fp = find_fixed_point(model.return_map, x0, step=scenario.jacobian_step[engine],
                              neutral=robot.neutral_section_index, workers=workers, progress=tick, smooth=True)
        period = model.section_to_section(fp.x)[1]
        gait = model.gait_step(fp.x)
        return Analysis(engine, built, fp, model.post_impact(fp.x), period, model.section.name, seeded_by,
                        margins={k: float(m) for k, m in gait.margins.items()},
                        violations=[str(v) for v in gait.violations],
                        domain_shares=domain_shares([{p.domain: p.t_end - p.t_start for p in gait.phases}]))
    sim = built.simulation()
    # No neutral coordinates here: MuJoCo's soft footstrike loads both feet for a moment, and on a slope
    # that turns a walker with a free heading (models/compass3d_divider/README.md).
    fp = find_fixed_point(sim.return_map, x0, tol=1e-9, step=scenario.jacobian_step[engine], workers=workers,
                          progress=tick)
    _, period, result = sim.section_to_section(fp.x)
    post_impact = result.steps[0].post_impact if sim.section.relabel else None
    # The run goes from the section's guard to the next (the footstrike's from an initial strike at t = 0).
    shares = domain_shares([domain_durations(0.0, result.events)])
    return Analysis(engine, built, fp, post_impact, period, sim.section.name, seeded_by, domain_shares=shares)


CONTINUATION_KEYS = ("fixed_point", "eigenvalues", "eigenvalue_magnitudes", "max_abs_eigenvalue", "stable",
                     "residual", "newton_iterations", "period_s")
"""What a continuation keeps of each fixed point's analysis summary."""


def continuation(name: str, key: str, values: list[float], engine: str, overrides: list[str] | None = None,
                 progress: Callable[[], None] | None = None, workers: int = 1) -> list[dict]:
    """Follow the period-one gait of scenario `name` along the values of the dotted key `key`, on
    `engine`: one row per value with CONTINUATION_KEYS of its analysis, or its 'error'.

    The first value's Newton starts as `analyze`'s; each next one from the secant through the last two
    fixed points found (natural-parameter continuation with a linear predictor), so that the branch is
    followed through the values where it is unstable. `progress` and `workers` as `analyze`'s.
    """
    rows: list[dict] = []
    found: list[tuple[float, np.ndarray]] = []
    for value in values:
        scenario = load_scenario(name, list(overrides or []) + [f"{key}={value!r}"])
        seed = None
        if len(found) == 1:
            seed = found[-1][1]
        elif found:
            (p0, x0), (p1, x1) = found[-2:]
            seed = x1 + (x1 - x0) * (value - p1) / (p1 - p0)
        try:
            summary = analyze(scenario, engine, progress, seed=seed, workers=workers).summary()
        except FixedPointError as exc:
            rows.append({"value": value, "error": str(exc)})
            continue
        found.append((value, np.array(list(summary["fixed_point"].values()))))
        rows.append({"value": value, **{k: summary[k] for k in CONTINUATION_KEYS}})
    return rows


def bifurcations(rows: list[dict]) -> list[dict]:
    """Where a continuation's branch changes stability between two neighbouring values, and how: the
    eigenvalue outside the unit circle on the unstable side tells a period doubling (real, through
    -1), a fold (real, through +1) or a Neimark-Sacker bifurcation (a complex pair). 'estimate' is
    where the largest eigenvalue magnitude, interpolated linearly between the two, is 1."""
    found = []
    for a, b in zip(rows, rows[1:]):
        if "error" in a or "error" in b or a["stable"] == b["stable"]:
            continue
        re, im = (b if a["stable"] else a)["eigenvalues"][0]
        kind = ("Neimark-Sacker (a complex pair through the unit circle)" if abs(im) > 1e-9 else
                "period doubling (an eigenvalue through -1)" if re < 0 else "fold (an eigenvalue through +1)")
        ma, mb = a["max_abs_eigenvalue"], b["max_abs_eigenvalue"]
        found.append({"between": [a["value"], b["value"]], "change": "loses stability" if a["stable"] else
                      "gains stability", "kind": kind, "eigenvalue": [re, im],
                      "estimate": a["value"] + (1.0 - ma) / (mb - ma) * (b["value"] - a["value"])})
    return found


SWEEP_KEYS = ("steps_completed", "fell", "fall_reason", "converged", "poincare_residual", "mean_speed_mps",
              "mean_step_length_m", "mean_step_width_m", "mean_period_s", "last_pre_impact")
"""What a sweep keeps of each run's summary."""


def _summary_row(name: str, overrides: list[str], steps: int, keys: tuple[str, ...]) -> dict:
    summary = run(load_scenario(name, overrides), steps).summary()
    return {k: summary[k] for k in keys}


def sweep(name: str, key: str, values: list[str], steps: int, overrides: list[str] | None = None,
          batch: Batch = Batch(), keys: tuple[str, ...] = SWEEP_KEYS) -> list[dict]:
    """Walk scenario `name` (with `overrides`) once per value of the dotted key `key` (values as TOML
    text, like --set), `steps` steps each, as `batch` runs them. One row per value, in order, with
    `keys` of each run's summary."""
    override_sets = [list(overrides or []) + [f"{key}={value}"] for value in values]
    for extra in override_sets:  # bad input fails here, before any run
        load_scenario(name, extra)
    rows = batch.map(_summary_row, name, override_sets, steps, keys)
    return [{"value": value, **row} for value, row in zip(values, rows)]


@dataclass(frozen=True)
class Placement:
    """Where the undisturbed walk is at the step a stress disturbance starts: the step's index, the
    distance along the ground from the start to the middle of that step's swing, and the length of
    PATCH_STEPS steps there, m."""

    step: int
    distance_m: float
    patch_m: float


PATCH_STEPS = 20
"""Steps of the undisturbed walk a rough patch (stress kind terrain_rms) is as long as."""


@dataclass(frozen=True)
class StressKind:
    """A disturbance `stress` can scale: what it is, the unit of its magnitude, the `--set` overrides
    of a magnitude at a placement, and whether it acts from the start (a changed robot: survival is
    converging to a gait of its own) or at the placement's step (survival is coming back to the
    undisturbed walk)."""

    doc: str
    unit: str
    overrides: Callable[[float, Placement], list[str]]
    from_start: bool = False
    largest: float = math.inf


def _push(direction_deg: float) -> Callable[[float, Placement], list[str]]:
    return lambda impulse, at: [f"disturbances.push.impulse_Ns={impulse!r}",
                                f"disturbances.push.direction_deg={direction_deg!r}", f"disturbances.push.step={at.step}"]


def _mass(sign: int) -> Callable[[float, Placement], list[str]]:
    return lambda fraction, at: [f"disturbances.mismatch.mass_scale={1 + sign * fraction!r}",
                                 f"disturbances.mismatch.inertia_scale={1 + sign * fraction!r}"]


def _step(sign: int) -> Callable[[float, Placement], list[str]]:
    return lambda height, at: [f"disturbances.terrain.step_height_m={sign * height!r}",
                               f"disturbances.terrain.step_distance_m={at.distance_m!r}"]


STRESS_KINDS = {
    "push_forward": StressKind("a push along the walking direction at the scenario's disturbances.push phase, "
                               "duration and target", "N s", _push(0.0)),
    "push_backward": StressKind("a push against the walking direction", "N s", _push(180.0)),
    "push_lateral": StressKind("a push to the walker's left", "N s", _push(90.0)),
    "mass_up": StressKind("the disturbances.mismatch target body heavier (mass and inertia) by this fraction, "
                          "the controller's model unchanged", "", _mass(+1), from_start=True),
    "mass_down": StressKind("the disturbances.mismatch target body lighter (mass and inertia) by this fraction, "
                            "the controller's model unchanged", "", _mass(-1), from_start=True, largest=1.0),
    "terrain_rms": StressKind(f"a rough patch of this RMS height, {PATCH_STEPS} steps long, at the scenario's "
                              "disturbances.terrain correlation length and seed", "m",
                              lambda rms, at: [f"disturbances.terrain.rms_m={rms!r}",
                                               f"disturbances.terrain.start_m={at.distance_m!r}",
                                               f"disturbances.terrain.length_m={at.patch_m!r}"]),
    "step_down": StressKind("a step down of this height", "m", _step(-1)),
    "step_up": StressKind("a step up of this height", "m", _step(+1)),
}
"""Disturbance kinds of `stress`, by name."""

RECONVERGENCE_TOLERANCE = 1e-3
"""A disturbed walk has reconverged when its pre-impact states stay this close (max norm, neutral
coordinates left out) to the undisturbed walk's at the same steps (on a converged gait, its fixed
point; on a walk still settling, where it would have been), or, for a changed robot, to its own last."""

RECONVERGED_STEPS = 5
"""Final steps of a disturbed walk that must all be reconverged for it to have survived."""

STEPS_AFTER_DISTURBANCE = 50
"""Steps a stress run walks after its disturbance's step, unless told otherwise."""


def _section_distance(robot: Robot, states: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Per row of `states` (steps x n section coordinates), the max-norm distance to `target` (the same
    shape, or one row) with the neutral coordinates (a free heading) left out."""
    kept = [i for i in range(len(robot.section_names)) if i not in robot.neutral_section_index]
    return np.abs(states[:, kept] - target[:, kept]).max(axis=1) if len(states) else np.zeros(0)


def _survival(row: dict, reference: np.ndarray | None, robot: Robot, at_step: int, steps: int) -> dict:
    """Did a disturbed run survive: walk all its steps, its last RECONVERGED_STEPS pre-impact states
    within RECONVERGENCE_TOLERANCE of `reference` (steps x n; None: of the run's own last state)?
    And how many steps after `at_step` did it take to stay there?"""
    names = robot.section_names
    states = np.array([[s["pre_impact"][n] for n in names] for s in row["steps"]]).reshape(-1, len(names))
    target = reference[:len(states)] if reference is not None else states[-1:]
    distance = _section_distance(robot, states, target)
    far = np.flatnonzero(distance >= RECONVERGENCE_TOLERANCE)
    last_far = far[-1] + 1 if len(far) else 0
    survived = not row["fell"] and row["steps_completed"] == steps and last_far <= len(states) - RECONVERGED_STEPS
    return {"value": row["value"], "survived": bool(survived), "fell": row["fell"],
            "fall_reason": row["fall_reason"], "steps_completed": row["steps_completed"],
            "reconverged_after_steps": int(max(0, last_far - at_step)) if survived else None,
            "final_distance": float(distance[-1]) if len(distance) and reference is not None else None}


def _placement(step_lengths: list[float], step: int) -> Placement:
    """Where a walk with these step lengths (m, one per step) is at `step`, along the ground."""
    lengths = np.array(step_lengths)
    return Placement(step, float(lengths[:step].sum() + 0.5 * lengths[step]),
                     float(lengths[step:step + PATCH_STEPS].sum()))


def stress(name: str, kind: str, values: list[float], steps: int | None = None, overrides: list[str] | None = None,
           batch: Batch = Batch(), bisections: int = 4, at_step: int = 100) -> dict:
    """Survival of scenario `name` under one disturbance kind (STRESS_KINDS) of each magnitude in
    `values`, `steps` steps each (default: the disturbance's step + STEPS_AFTER_DISTURBANCE), the
    disturbance otherwise as the scenario's `disturbances` section sets it. A disturbance that is not
    from the start acts at step `at_step`, placed on the ground where the undisturbed walk (the
    scenario as given) is then. The undisturbed walk and the values run as `batch` runs them (the sweep
    machinery); then the largest survived magnitude is bisected `bisections` times between the last
    survived and the first failed value.

    Raises:
        InputError: an unknown kind, a magnitude out of the kind's range, a disturbance too late to
            judge, or a scenario whose undisturbed walk falls (no gait to come back to).
    """
    if kind not in STRESS_KINDS:
        raise InputError(f"stress kind '{kind}': expected one of {', '.join(STRESS_KINDS)}")
    stressed = STRESS_KINDS[kind]
    if not values or min(values) <= 0 or max(values) >= stressed.largest:
        bound = f" below {stressed.largest:g}" if math.isfinite(stressed.largest) else ""
        raise InputError(f"--values {' '.join(map(str, values))}: expected positive magnitudes{bound} "
                         f"({stressed.unit or 'fractions'})")
    overrides = list(overrides or [])
    scenario = load_scenario(name, overrides)
    steps = steps or at_step + STEPS_AFTER_DISTURBANCE
    at_step = 0 if stressed.from_start else at_step
    if at_step + RECONVERGED_STEPS > steps:
        raise InputError(f"--at-step {at_step}: expected a step at least {RECONVERGED_STEPS} before the last of "
                         f"the {steps} walked")
    robot = load_robot(scenario.robot)
    keys = ("steps_completed", "fell", "fall_reason", "steps")
    undisturbed = batch.map(_summary_row, name, [overrides], steps, keys + ("converged",))[0]
    if undisturbed["fell"]:
        raise InputError(f"{name}: the undisturbed walk falls at step {undisturbed['steps_completed']} of {steps}: "
                         f"{undisturbed['fall_reason']}")
    names = robot.section_names
    reference = None if stressed.from_start else \
        np.array([[s["pre_impact"][n] for n in names] for s in undisturbed["steps"]])
    placement = _placement([s["step_length_m"] for s in undisturbed["steps"]], at_step)
    for value in values:  # bad input fails here, before any run
        load_scenario(name, overrides + stressed.overrides(value, placement))

    def judged(magnitudes: list[float]) -> list[dict]:
        rows = batch.map(_summary_row, name, [overrides + stressed.overrides(v, placement) for v in magnitudes],
                         steps, keys)
        return [_survival({"value": v, **r}, reference, robot, at_step, steps)
                for v, r in zip(magnitudes, rows)]

    rows = judged(sorted(values))
    survived = [r["value"] for r in rows if r["survived"]]
    failed = [r["value"] for r in rows if not r["survived"]]
    low = max((v for v in survived if not failed or v < min(failed)), default=0.0)
    high = min(failed, default=None)
    bisected = []
    if high is not None:
        for _ in range(bisections):
            middle = (low + high) / 2
            bisected += judged([middle])
            low, high = (middle, high) if bisected[-1]["survived"] else (low, middle)
    return {"scenario": name, "kind": kind, "what": stressed.doc, "unit": stressed.unit, "steps": steps,
            "at_step": None if stressed.from_start else at_step, "at_distance_m": placement.distance_m,
            "undisturbed_converged": undisturbed["converged"], "overrides": overrides,
            "rows": rows, "bisection": bisected,
            "largest_survived": low if any(r["survived"] for r in rows + bisected) else None,
            "first_failed": high}


def hybrid_walk(scenario: Scenario, steps: int | None = None) -> tuple[Setup, HybridModel, list[HybridStep], str | None]:
    """Walk the scenario on the hybrid model (WALKING_TOLERANCE) from its initial state, on its step up
    or down if it has one: (setup, model, the steps walked, why it fell or None)."""
    built = setup(scenario)
    q, v, pre_impact = built.initial_state()
    model = built.hybrid(WALKING_TOLERANCE, disturbed=True)
    walked: list[HybridStep] = []
    try:
        if pre_impact:
            q, v, _ = model.reset(built.robot.relabeling_domain, q, v)
        for step in model.steps(q, v, steps or scenario.steps):
            walked.append(step)
    except Fall as fall:
        return built, model, walked, str(fall)
    return built, model, walked, None


@dataclass(frozen=True)
class Axis:
    """One axis of a basin map: a dotted initial-state key and `count` evenly spaced values from `low`
    to `high` (in the key's unit)."""

    key: str
    low: float
    high: float
    count: int

    @property
    def values(self) -> list[float]:
        return [float(v) for v in np.linspace(self.low, self.high, self.count)]


BASIN_KEYS = ("initial_state.offset.", "initial_state.coordinates.")
"""What a basin map may vary: an initial section coordinate, as an offset or outright."""
BASIN_OUTCOMES = ("gait", "other attractor", "undecided", "fell")
"""Where a start of a basin map ends (`_basin_outcome`)."""
BASIN_WINDOW = 10
"""Final steps over which a walk that is not on the gait must repeat to be on another attractor."""


def _section_walk(name: str, overrides: list[str], steps: int, engine: str) -> dict:
    """Walk scenario `name` with `overrides` `steps` steps on `engine`: its pre-impact section states
    (one list per step) and whether and why it fell (a batch job: JSON data only)."""
    scenario = load_scenario(name, overrides)
    if engine == "hybrid":
        built, _, walked, fell = hybrid_walk(scenario, steps)
        states = [built.robot.section_coordinates(s.q_minus, s.v_minus).tolist() for s in walked]
        return {"pre_impact": states, "fell": fell is not None, "fall_reason": fell}
    result = run(scenario, steps).result
    return {"pre_impact": [r.pre_impact.tolist() for r in result.steps], "fell": result.fell,
            "fall_reason": result.fall_reason}


def _basin_outcome(walk: dict, robot: Robot, gait: np.ndarray, tolerance: float) -> dict:
    """Where one start ended, judged on its pre-impact states against the gait's section state `gait`:
    - 'fell' before the batch's steps;
    - 'gait': its last state within RECONVERGENCE_TOLERANCE of the fixed point (max norm, the neutral
      heading left out); `steps_to_gait` counts the steps until it stayed there;
    - 'other attractor': the last BASIN_WINDOW states repeat to `tolerance` with some period p, come no
      closer to the gait over them than `tolerance` (a slow approach repeats too), and not as the gait
      does: p > 1, or a period-one orbit at least 10 RECONVERGENCE_TOLERANCE away;
    - 'undecided': none of these within the steps (still on its way, or wandering)."""
    states = np.array(walk["pre_impact"]).reshape(-1, len(robot.section_names))
    distance = _section_distance(robot, states, gait[None, :])
    far = np.flatnonzero(distance >= RECONVERGENCE_TOLERANCE)
    period = repeat_period(states, tolerance, BASIN_WINDOW)
    approaching = len(distance) >= BASIN_WINDOW and distance[-BASIN_WINDOW] - distance[-1] > tolerance
    if walk["fell"]:
        outcome = "fell"
    elif distance[-1] < RECONVERGENCE_TOLERANCE:
        outcome = "gait"
    elif period is not None and not approaching and (period > 1 or distance[-1] >= 10 * RECONVERGENCE_TOLERANCE):
        outcome = "other attractor"
    else:
        outcome = "undecided"
    return {"outcome": outcome, "steps_completed": len(states), "fall_reason": walk["fall_reason"],
            "steps_to_gait": int(far[-1] + 1 if len(far) else 0) if outcome == "gait" else None,
            "period": period if outcome == "other attractor" else None,
            "final_distance": float(distance[-1]) if len(distance) else None,
            "final_state": dict(zip(robot.section_names, map(float, states[-1]))) if len(states) else None}


def _on_slice(axis: Axis, scenario: Scenario, state: dict[str, float]) -> float:
    """The value of a basin axis's key that starts the walk at section coordinates `state`."""
    coordinate = axis.key.rsplit(".", 1)[1]
    if axis.key.startswith("initial_state.coordinates."):
        return state[coordinate]
    return state[coordinate] - scenario.initial_coordinates[coordinate] + scenario.initial_offset.get(coordinate, 0.0)


def basin(name: str, x: Axis, y: Axis, steps: int, engine: str, overrides: list[str] | None = None,
          batch: Batch = Batch()) -> dict:
    """The basin of attraction of scenario `name`'s gait on a 2-D slice of its initial section: one walk
    of `steps` steps on `engine` from each point of the grid x × y (two initial-state keys, BASIN_KEYS),
    every other coordinate as the scenario sets it, each judged by `_basin_outcome` against the gait,
    the state the scenario's own walk (its `steps`, on the same engine) settles on: a continuing
    MuJoCo walk settles a little off the fixed point of `analyze`'s return map, which restarts every
    step from section coordinates (2.5e-3 rad/s on compass-passive-slope). The walks, the scenario's
    own first, run as `batch` runs them.

    Raises:
        InputError: a key that is not an initial section coordinate, a bad grid, or a scenario whose
            own walk does not settle on a period-one gait (no gait to come back to).
    """
    overrides = list(overrides or [])
    scenario = load_scenario(name, overrides)
    robot = load_robot(scenario.robot)
    for flag, axis in (("--x", x), ("--y", y)):
        coordinate = axis.key.rsplit(".", 1)[-1]
        if not axis.key.startswith(BASIN_KEYS) or coordinate not in robot.section_names:
            raise InputError(f"{flag} {axis.key}: expected initial_state.offset.NAME or initial_state.coordinates.NAME "
                             f"with NAME one of {', '.join(robot.section_names)}")
        if axis.count < 2 or not axis.low < axis.high:
            raise InputError(f"{flag} {axis.key} {axis.low:g} {axis.high:g} {axis.count}: expected LO < HI and "
                             "at least 2 values")
    if x.key.rsplit(".", 1)[1] == y.key.rsplit(".", 1)[1]:
        raise InputError(f"--x {x.key}, --y {y.key}: expected two different coordinates")
    if steps < BASIN_WINDOW + MAX_PERIOD:
        raise InputError(f"--steps {steps}: expected at least {BASIN_WINDOW + MAX_PERIOD}, the steps over which "
                         "another attractor is recognised")
    grid = [(a, b) for b in y.values for a in x.values]  # rows of constant y, bottom up
    override_sets = [overrides + [f"{x.key}={a!r}", f"{y.key}={b!r}"] for a, b in grid]
    for extra in override_sets:  # bad input fails here, before any run
        load_scenario(name, extra)
    own = batch.map(_section_walk, name, [overrides], scenario.steps, engine)[0]
    gait_walk = np.array(own["pre_impact"])
    if own["fell"] or repeat_period(gait_walk, scenario.tolerance, scenario.window) != 1:
        why = f"falls at step {len(gait_walk)}: {own['fall_reason']}" if own["fell"] else \
            f"does not settle on a period-one gait to {scenario.tolerance:g} over its last {scenario.window} steps"
        raise InputError(f"{scenario.source}: its own walk of {scenario.steps} steps on {engine} {why}; "
                         "no gait to map the basin of")
    gait = gait_walk[-1]
    walks = batch.map(_section_walk, name, override_sets, steps, engine)
    points = [{"x": a, "y": b, **_basin_outcome(w, robot, gait, scenario.tolerance)} for (a, b), w in zip(grid, walks)]
    names = robot.section_names
    # A post-impact initial state is the rigid reset's (whatever the engine): so is the gait's point on the slice.
    start = setup(scenario).hybrid().post_impact(gait) if scenario.initial_section == "post_impact" else gait
    start = dict(zip(names, map(float, start)))
    return {"scenario": scenario.name, "engine": engine, "steps": steps, "overrides": overrides,
            "initial_section": scenario.initial_section,
            "reconvergence_tolerance": RECONVERGENCE_TOLERANCE, "repeat_tolerance": scenario.tolerance,
            "repeat_window": BASIN_WINDOW,
            "x": {"key": x.key, "values": x.values}, "y": {"key": y.key, "values": y.values},
            "gait": dict(zip(names, map(float, gait))), "gait_from_steps": scenario.steps,
            "gait_on_slice": [_on_slice(x, scenario, start), _on_slice(y, scenario, start)],
            "counts": {o: sum(p["outcome"] == o for p in points) for o in BASIN_OUTCOMES},
            "points": points}


def _magnitudes(eigenvalues: np.ndarray) -> list[float]:
    """Eigenvalue magnitudes, largest first, as a gait file keeps them."""
    return sorted(map(float, np.abs(eigenvalues)), reverse=True)


def _command(words: list[str], overrides: list[str]) -> str:
    """The command line that made a gait file, with the --set overrides it was given."""
    return " ".join(words + [f"--set {o}" for o in overrides])


def optimize(search: GaitSearch, max_eigenvalue: float | None = None,
             progress: Callable[[str, int, dict[str, float]], None] | None = None,
             minimize_cost: bool = False, workers: int = 1, overrides: list[str] | None = None) -> tuple[DesignedGait, GaitFile]:
    """`bipedsim optimize`: the scenario's gait search (`bipedsim.analysis.hzd_gait.design_gait`) on its
    ground, and the gait file of the result. `max_eigenvalue` (else the scenario's, 0 for none) bounds
    the restricted map's spectral radius; `minimize_cost` adds eq. 68's minimisation; `workers`
    processes compute the Jacobians' columns; `overrides`, the --set the search was loaded with, go
    into the gait file's provenance."""
    robot = load_robot(search.robot)
    ground = Ground(slope=math.radians(search.slope_deg), friction=search.friction)
    placeholder = CONTROLLERS["passive"](robot, {})  # each candidate gait's controller replaces it

    def model(tolerance: float) -> HybridModel:
        return HybridModel(robot, ground, placeholder, max_step_duration=search.max_step_duration_s,
                           min_hip_height=search.min_hip_height_m, tolerance=tolerance)

    bound = search.max_eigenvalue if max_eigenvalue is None else max_eigenvalue
    design = GaitDesign(list(search.outputs), search.phase_function, search.degree, list(search.chart) or None,
                        dict(search.settings), search.start)
    problem = GaitProblem(search.speed_mps, search.torque_limit_Nm, search.min_clearance_m, max_eigenvalue=bound or None)
    designed = design_gait(model(search.tolerance), model(ANALYSIS_TOLERANCE), design, problem, progress, minimize_cost,
                           workers)
    step, fp = designed.search.gait.step, designed.fixed_point
    command = _command([f"bipedsim optimize {search.name}", *(["--minimize-cost"] if minimize_cost else []),
                        *([f"--max-eigenvalue {max_eigenvalue:g}"] if max_eigenvalue else [])], list(overrides or []))
    gait = GaitFile(
        robot=robot.name, controller="hzd", params=designed.params,
        x_minus=designed.params["x_minus"],
        speed_mps=step.step_length / step.duration, step_length_m=step.step_length, period_s=step.duration,
        margins=designed.search.margins,
        eigenvalues={"restricted map, hybrid engine": _magnitudes(designed.restricted_eigenvalues),
                     "full state, hybrid engine": _magnitudes(fp.eigenvalues)},
        provenance={"command": command, "admissible": designed.search.success,
                    "message": designed.search.message, "steps_evaluated": designed.steps_evaluated,
                    "seconds": designed.seconds})
    return designed, gait


def _repository_path(path: str) -> str:
    """A path relative to the repository when it lies inside (models/...), so that a gait file's
    provenance does not name the machine it was made on."""
    resolved = Path(path).resolve()
    return str(resolved.relative_to(ROOT)) if resolved.is_relative_to(ROOT) else path


def stabilize(scenario: Scenario, output: str, weight: float = 1.0, workers: int = 1,
              overrides: list[str] | None = None) -> tuple[EventUpdate, GaitFile]:
    """`bipedsim stabilize`: an event-based update of `output` for the scenario's HZD gait
    (`bipedsim.analysis.event_update`), designed and analysed on its rigid model (the Jacobians in
    `workers` processes), and the gait file of the stabilised gait: the scenario's gait file with the
    update in its params. `overrides`, the --set the scenario was loaded with, go into its provenance."""
    if scenario.controller != "hzd" or not scenario.gait:
        raise InputError(f"{scenario.source}: key 'controller.gait': an event-based update is designed for an HZD "
                         f"gait file; the scenario has controller {scenario.controller!r} and gait {scenario.gait!r}")
    built = setup(scenario)
    update = design_event_update(built.hybrid(), dict(scenario.controller_params), output, weight, workers)
    source = read_gait(scenario.gait)
    gait = replace(source, params=update.params, eigenvalues={
        **source.eigenvalues,
        "full state, hybrid engine, with the event-based update": _magnitudes(update.closed_loop.eigenvalues),
        "linearised, with the event-based update (A + B K)": _magnitudes(update.predicted)},
        provenance={"command": _command([f"bipedsim stabilize {scenario.name} --output {output} --weight {weight:g}"],
                                        list(overrides or [])),
                    "gait": _repository_path(scenario.gait), "gait provenance": source.provenance})
    return update, gait
