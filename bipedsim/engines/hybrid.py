"""The idealized hybrid model: rigid contact, instantaneous impacts (tutorial sec. 3-4, eq. 51).

The robot's domains (`bipedsim.model.domains`, declared in its robot.toml) on a cycle, in the
relabeled frame where the stance leg is 'left':

  * flow: the KKT dynamics with the domain's contacts and joint locks held (tutorial eqs. 14-18,
    22), integrated with scipy's DOP853 stepper;
  * guard: a contact point reaching the ground (`foot_height`: its height above the stance contact's
    ground plane, moving down, armed only once the foot is ahead of the stance foot and above the
    ground), a joint reaching a value (`joint`: a knee straightening), or a contact's normal force
    vanishing (`lift_off`);
  * reset: a rigid impact onto the domain's impact constraints (tutorial eqs. 43-47) or none, then
    the mirror map if the domain relabels the legs;
  * admissibility (eq. 29) checked along every phase and at every impact: normal forces, friction
    pyramids, ZMP conditions, locking torques, impulses, lift-off of released contacts, and the
    swing foot's clearance above the ground (the unilateral constraint of eq. 28; not for robots with
    the scuffing exemption, whose straight swing leg dips below the ground near mid-stance, as the
    papers assume).

One step runs the cycle from the domain after a relabeling reset through the next relabeling reset.
The Poincaré section is the guard of a named domain (default: the relabeling one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial
from typing import Callable, Iterator

import numpy as np
import pinocchio as pin
from scipy.integrate import DOP853, solve_ivp
from scipy.optimize import brentq

from bipedsim.dynamics.admissibility import (
    Check,
    Violation,
    clearance_check,
    constraint_checks,
    liftoff_check,
    swing_clearance,
)
from bipedsim.dynamics.constrained import Dynamics, split_multipliers
from bipedsim.errors import Fall, ModelError
from bipedsim.model.constraints import FrameContact
from bipedsim.model.domains import LEGS, Domain
from bipedsim.model.robot import Robot
from bipedsim.model.terrain import Ground
from controllers.base import NUMERICAL_FAILURES, ControlInput, Controller, non_finite_torque

_RISER_GAP = 1e-6
"""Height (m) of the landing foot above the terrain at a located footstrike beyond which the guard did
not reach 0 but jumped through it: at the edge of a step up, the foot meeting its riser."""

ANALYSIS_TOLERANCE = 1e-11
"""Integration tolerance (relative and absolute) for Poincaré analysis: finite-difference Jacobians
with steps of 1e-6 to 1e-5 need the return map far more accurate than the step."""
WALKING_TOLERANCE = 1e-5
"""Integration tolerance for walking (warm-ups, benchmarks): the compass walk settles within 1e-5 of
the fixed point found at ANALYSIS_TOLERANCE, its period within 1e-5 s (tests/test_hybrid.py)."""

_GUARD, _ARM, _FALLEN, _RATES = 0, 1, 2, 3  # entries of `HybridModel._watch`
_MAX_STEP_GROWTH = 2.0
"""Largest growth of the step size from one accepted step to the next (scipy allows 10: on these
flows the longer steps it then tries fail their error test, each wasting 12 evaluations;
tests/test_hybrid.py checks the cap holds)."""
_EVENT_TIME_TOLERANCE = 1e-3
"""Event times are located to this fraction of the integration tolerance, in s: a state off by
|dy/dt| times that, well inside the integration error."""
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass
class Phase:
    """One domain's stretch of a step: start and end times, s."""

    domain: str
    t_start: float
    t_end: float


@dataclass
class _Flow:
    """One domain's integration: the accepted solver points (t, y), the last one on the guard, with the
    constraint multipliers the flow computed there (None where it did not), and the located extrema
    (t, y) of the swing contact points' heights."""

    times: list[float]
    states: list[np.ndarray]
    multipliers: list[np.ndarray | None]
    extrema: list[tuple[float, np.ndarray]]

    def append(self, t: float, y: np.ndarray, multipliers: np.ndarray | None) -> None:
        self.times.append(t)
        self.states.append(y)
        self.multipliers.append(multipliers)


@dataclass
class HybridStep:
    """One step of the hybrid model: the domain cycle from a relabeled state to the next relabeling.

    Attributes:
        q_start, v_start: relabeled state the step began from.
        q_minus, v_minus: state just before the section domain's reset (stance leg still 'left').
        q_next, v_next: relabeled state after the step's relabeling reset (the next step's start).
        duration: step period, s.
        step_length: distance along the ground between the two feet at the relabeling reset, m.
        phases: the domains visited, in order.
        margins: smallest margin of every admissibility check over the step (positive: admissible).
        violations: every check that failed, where it failed worst.
        min_normal_force: smallest contact normal force over the step, N.
        max_friction_ratio: largest |tangential| / normal of any contact over the step.
        swing_clearance: how close the swing leg's contact points came to the ground between lift-off
            and footstrike (`admissibility.swing_clearance`), m; NaN with the scuffing exemption.
        flows: per phase, (domain name, the integrator's accepted times, the states [q, v] there).
    """

    q_start: np.ndarray
    v_start: np.ndarray
    q_minus: np.ndarray
    v_minus: np.ndarray
    q_next: np.ndarray
    v_next: np.ndarray
    duration: float
    step_length: float
    phases: list[Phase] = field(default_factory=list)
    margins: dict[str, float] = field(default_factory=dict)
    violations: list[Violation] = field(default_factory=list)
    min_normal_force: float = np.inf
    max_friction_ratio: float = 0.0
    swing_clearance: float = np.nan
    flows: list[tuple[str, list[float], list[np.ndarray]]] = field(default_factory=list)


class HybridModel:
    """Rigid-contact walking model of a robot on a ground, driven by a controller.

    Args:
        robot: the robot (its Pinocchio model and declared domains).
        ground: slope and friction coefficient.
        controller: computes torques from the relabeled state.
        max_step_duration: a step longer than this (s) counts as a stall.
        min_hip_height: hip height above the ground (m) below which the walker has fallen.
        section: the domain whose guard is the Poincaré section (default: the relabeling one).
        tolerance: relative and absolute tolerance of the integration (ANALYSIS_TOLERANCE for
            return maps and their derivatives, WALKING_TOLERANCE for walks).
    """

    def __init__(self, robot: Robot, ground: Ground, controller: Controller,
                 max_step_duration: float = 3.0, min_hip_height: float = 0.5,
                 section: str | None = None, tolerance: float = ANALYSIS_TOLERANCE):
        self.robot, self.ground, self.controller = robot, ground, controller
        self.dynamics = Dynamics(robot, ground.axes)
        self.domains = robot.domains
        self.first_domain = robot.first_domain
        if section and section not in self.domains:
            raise ModelError(f"unknown section domain '{section}'; domains: {', '.join(self.domains)}")
        self.section = self.domains[section] if section else robot.relabeling_domain
        self.max_step_duration, self.min_hip_height = max_step_duration, min_hip_height
        self.tolerance = tolerance
        self._kinematics = robot.model.createData()
        self._last_flow: tuple[np.ndarray | None, np.ndarray | None] = (None, None)

    # ------------------------------------------------------------------------------ flow
    def _split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return y[: self.robot.nq], y[self.robot.nq:]

    def _input(self, domain: Domain, t: float, q: np.ndarray, v: np.ndarray, step: int, step_time: float) -> ControlInput:
        return ControlInput(t, q, v, "left" if step % 2 == 0 else "right", step, step_time, domain)

    def torques(self, domain: Domain, t: float, q, v, step: int = 0, t0: float = 0.0) -> np.ndarray:
        """The controller's torques at (q, v) in a domain, `step` having begun at t0.

        Raises:
            Fall: the controller failed (`_control`) or gave a torque that is not finite.
        """
        x = self._input(domain, t, q, v, step, t - t0)
        u = self._control(self.controller.torques, x)
        if not math.isfinite(u.dot(u)):
            raise Fall(non_finite_torque(self.robot, u, x.stance), t)
        return u

    @staticmethod
    def _control(method: Callable[[ControlInput], np.ndarray | None], x: ControlInput) -> np.ndarray | None:
        """A controller method at x; its numerical failure (`NUMERICAL_FAILURES`) is a Fall at x.t."""
        try:
            return method(x)
        except NUMERICAL_FAILURES as exc:
            raise Fall(f"controller failed: {exc}", x.t) from exc

    def constrained(self, domain: Domain, t: float, q, v, step: int = 0, t0: float = 0.0):
        """(acceleration, multipliers) in a domain."""
        tau = self.robot.B.dot(self.torques(domain, t, q, v, step, t0))
        return self.dynamics.constrained_acceleration(q, v, tau, domain.constraints)

    def flow(self, t: float, y: np.ndarray, domain: Domain, step: int = 0, t0: float = 0.0) -> np.ndarray:
        """dy/dt of y = (q, v) in a domain."""
        q, v = self._split(y)
        a, multipliers = self.constrained(domain, t, q, v, step, t0)
        self._last_flow = (y, multipliers)  # the solver's accepted points reuse them (`_integrate`)
        return np.concatenate([self.robot.configuration_rate(q, v), a])

    # ------------------------------------------------------------------------------ events
    def _swing_points(self, domain: Domain) -> list[tuple[str, int]]:
        """(label, frame) of the contact points whose clearance the domain must keep: those of a leg it
        does not hold (none with the scuffing exemption)."""
        if self.robot.scuffing_exemption:
            return []
        return [(f"{leg} {c.name}", c.frame_id) for leg in LEGS if not domain.holds(leg)
                for c in self.robot.legs[leg].contacts]

    def _heights(self, domain: Domain, frames: list[int], y: np.ndarray) -> np.ndarray:
        """Heights of frames above the ground plane through the domain's first (stance) contact at
        state y, m."""
        data = self._kinematics
        pin.framesForwardKinematics(self.robot.model, data, y[: self.robot.nq])
        stance = data.oMf[domain.contacts[0].frame_id].translation
        return np.array([self.ground.normal @ (data.oMf[f].translation - stance)
                         - self.ground.rise(data.oMf[f].translation, stance) for f in frames])

    def _watch(self, domain: Domain, frames: list[int], t: float, y: np.ndarray, step: int, t0: float) -> np.ndarray:
        """The phase's event functions at (t, y), from one kinematics pass:

          * the guard: the landing point's height above the ground plane through the stance contact
            (measured from the stance contact, not the world origin, so that the guard depends on the
            joint coordinates alone and the return map is well defined off the section), a joint's
            distance to its value, or a lifting contact's normal force; it ends the phase crossing 0
            in its direction, once armed;
          * arming: positive once the landing point is ahead of the stance contact and above the
            ground, or the joint is its margin away from the value (always, for a lift-off);
          * fallen: the hip's height above the ground less the minimum, which ends the walk falling
            through 0;
          * the normal rates of the swing contact points `frames`, whose zeros are their heights'
            local extrema (the clearance needs them exactly: solver steps may miss a dip).
        """
        q, v = self._split(y)
        model, g = self.robot.model, domain.guard
        if self._last_flow[0] is y:  # the flow was last evaluated here: its kinematics stand
            data = self.dynamics.data
        else:
            data = self._kinematics
            pin.forwardKinematics(model, data, q, v)

        def position(frame_id: int) -> np.ndarray:
            return pin.updateFramePlacement(model, data, frame_id).translation

        if g.kind == "foot_height":
            landing, stance = position(g.frame_id), position(domain.contacts[0].frame_id)
            offset = landing - stance
            guard = float(self.ground.normal.dot(offset)) - self.ground.rise(landing, stance)
            arm = min(guard, float(self.ground.forward.dot(offset)))
        elif g.kind == "joint":
            guard = float(y[g.q_index] - g.value)
            arm = abs(guard) - g.arm_margin
        else:
            _, lam = self.constrained(domain, t, q, v, step, t0)
            guard, arm = float(split_multipliers(domain.constraints, lam)[g.contact][2]), 1.0
        fallen = float(self.ground.height(position(self.robot.hip_frame_id))) - self.min_hip_height
        rates = [float(self.ground.normal @ pin.getFrameVelocity(model, data, f, _LWA).linear) for f in frames]
        return np.array([guard, arm, fallen, *rates])

    def guard_value(self, domain: Domain, y: np.ndarray, step: int = 0, t0: float = 0.0) -> float:
        """The domain's guard function at y = (q, v) (see `_watch`)."""
        return float(self._watch(domain, [], t0, y, step, t0)[_GUARD])

    def _integrate(self, domain: Domain, y0: np.ndarray, t0: float, t_end: float, step: int, t_step: float,
                   frames: list[int]) -> _Flow:
        """Integrate a domain's flow from (t0, y0) to its guard, stepping scipy's DOP853 (its step growth
        capped by `max_step`, _MAX_STEP_GROWTH) and watching the events (`_watch`) once per accepted
        step; a crossing inside a step is located on the step's dense output (Brent's method). A fall
        raises `Fall`."""
        solver = DOP853(lambda t, y: self.flow(t, y, domain, step, t_step), t0, y0, t_end,
                        rtol=self.tolerance, atol=self.tolerance)
        watch = partial(self._watch, domain, frames, step=step, t0=t_step)
        direction = float(domain.guard.direction) if domain.guard.kind == "joint" else -1.0  # heights, forces fall
        flow = _Flow([t0], [y0], [None], [])
        time_tolerance = _EVENT_TIME_TOLERANCE * self.tolerance
        t, values = t0, watch(t0, y0)
        armed = values[_ARM] > 0
        while True:
            message = solver.step()
            solver.max_step = _MAX_STEP_GROWTH * solver.step_size
            if solver.status == "failed":
                raise Fall(f"integration failed in domain '{domain.name}': {message}", t)
            t_new, y_new = solver.t, solver.y
            new = watch(t_new, y_new)
            crossings = _Crossings(solver, watch, time_tolerance)
            t_from, guard_from = t, values[_GUARD]
            if not armed and new[_ARM] > 0:
                armed = True
                if direction * new[_GUARD] >= 0:  # past the guard at the step's end: did it cross after arming?
                    t_from = crossings.find(_ARM, t, values[_ARM], new[_ARM], 1.0)
                    guard_from = watch(t_from, crossings.state(t_from))[_GUARD]
            t_guard = crossings.find(_GUARD, t_from, guard_from, new[_GUARD], direction) if armed else None
            if t_guard is not None and self.ground.terrain is not None and domain.guard.kind == "foot_height" \
                    and abs(watch(t_guard, crossings.state(t_guard))[_GUARD]) > _RISER_GAP:
                raise Fall("the landing foot met the riser of a step up (the guard jumped through 0 at its edge)",
                           t_guard)
            t_fall = crossings.find(_FALLEN, t, values[_FALLEN], new[_FALLEN], -1.0)
            if t_fall is not None and (t_guard is None or t_fall < t_guard):
                raise Fall("hip fell below the minimum height", t_fall)
            t_stop = t_new if t_guard is None else t_guard
            for i in range(_RATES, new.size):
                t_extremum = crossings.find(i, t, values[i], new[i], 0.0)
                if t_extremum is not None and t_extremum <= t_stop:
                    flow.extrema.append((t_extremum, crossings.state(t_extremum)))
            if t_guard is not None:
                flow.append(t_guard, crossings.state(t_guard), None)
                return flow
            y_last, multipliers = self._last_flow
            flow.append(t_new, y_new, multipliers if y_last is y_new else None)
            if solver.status == "finished":
                raise Fall(f"no transition out of domain '{domain.name}' within {self.max_step_duration} s "
                           "of the step start", t_new)
            t, values = t_new, new

    # ------------------------------------------------------------------------------ resets
    def reset(self, domain: Domain, q: np.ndarray, v_minus: np.ndarray, t: float = 0.0,
              step: int = 0) -> tuple[np.ndarray, np.ndarray, list[Check]]:
        """A domain's reset: the rigid impact onto its impact constraints (tutorial eqs. 45-47), if
        any, then relabeling if the domain relabels (a footstrike: the controller's `on_impact` sees
        the pre-impact state first).

        Returns:
            (q_plus, v_plus, checks): the post-reset state and the impact's admissibility checks
            (impulses, lift-off of released contacts).
        """
        checks: list[Check] = []
        v_plus = v_minus
        if domain.relabel:
            self._control(self.controller.on_impact, self._input(domain, t, q, v_minus, step, 0.0))
        if domain.impact is not None:
            v_plus, impulse = self.dynamics.impact(q, v_minus, domain.impact)
            checks += constraint_checks(domain.impact, split_multipliers(domain.impact, impulse),
                                        self.ground.friction, "impulse")
            held = {c.frame_id for c in domain.impact if isinstance(c, FrameContact)}
            for c in domain.contacts:
                if c.frame_id not in held:
                    velocity = self.dynamics.frame_velocity(q, v_plus, c.frame_id)
                    checks.append(liftoff_check(c, float(self.ground.normal @ velocity)))
        if domain.relabel:
            return self.robot.mirror.q(q), self.robot.mirror.v(v_plus), checks
        return q, v_plus, checks

    # -------------------------------------------------------------------------------- steps
    def step(self, q: np.ndarray, v: np.ndarray, t0: float = 0.0, step: int = 0,
             start: Domain | None = None, stop: Domain | None = None, until: Domain | None = None) -> HybridStep:
        """Integrate from the relabeled state (q, v) in domain `start` (default: the first domain of
        the cycle) through the relabeling reset, recording the state just before the reset of domain
        `stop` (default: the section domain) as the step's pre-impact state. With `until`, end at that
        domain's guard instead, before its reset (q_next, v_next are then the state at the guard).

        Raises:
            Fall: the hip dropped below its minimum height, no transition came within the step limit, or
                the controller failed.
        """
        domain, stop = start or self.first_domain, stop or self.section
        if domain is self.first_domain:  # a step starts just after a relabeling impact
            self._control(self.controller.on_footstrike, self._input(domain, t0, q, v, step, 0.0))
        t, t_end = t0, t0 + self.max_step_duration
        record = HybridStep(q, v, q, v, q, v, 0.0, 0.0)
        worst: dict[str, tuple[float, Check, float, str]] = {}
        swing: list[tuple[float, np.ndarray, str]] = []  # (t, heights of the swing contact points, domain)
        y = np.concatenate([q, v])
        while True:
            points = self._swing_points(domain)
            frames = [frame for _, frame in points]
            t_phase = t
            flow = self._integrate(domain, y, t, t_end, step, t0, frames)
            t, y = flow.times[-1], flow.states[-1]
            record.phases.append(Phase(domain.name, t_phase, t))
            record.flows.append((domain.name, flow.times, flow.states))
            for ti, yi, multipliers in zip(flow.times, flow.states, flow.multipliers):
                self._check_phase(domain, ti, yi, step, t0, record, worst, multipliers)
            if frames:
                swing += [(ti, self._heights(domain, frames, yi), domain.name, points)
                          for ti, yi in [*zip(flow.times, flow.states), *flow.extrema]]
            q_minus, v_minus = self._split(y)
            if domain.name == stop.name:
                record.q_minus, record.v_minus = q_minus, v_minus
            if until is not None and domain.name == until.name:
                q_plus, v_plus = q_minus, v_minus
                break
            if domain.relabel:
                pin.framesForwardKinematics(self.robot.model, self._kinematics, q_minus)
                feet = [self._kinematics.oMf[self.robot.legs[leg].frame_id].translation for leg in LEGS]
                record.step_length = float(abs(self.ground.forward @ (feet[1] - feet[0])))
            q_plus, v_plus, checks = self.reset(domain, q_minus, v_minus, t, step)
            for check in checks:
                _keep_worst(worst, check, t, domain.name)
            y = np.concatenate([q_plus, v_plus])
            if domain.relabel:
                break
            domain = self.domains[domain.next]
        if swing:
            self._check_clearance(swing, record, worst)
        record.q_next, record.v_next = q_plus, v_plus
        record.duration = t - t0
        record.margins = {name: margin for name, (margin, *_rest) in worst.items()}
        record.violations = [Violation(step, when, where, check.quantity, check.value, check.limit, check.margin)
                             for margin, check, when, where in worst.values() if margin <= 0]
        return record

    def walk(self, q: np.ndarray, v: np.ndarray, steps: int) -> list[HybridStep]:
        """`steps` steps from the relabeled post-impact state (q, v), each from where the last ended,
        on one clock from t = 0.

        Raises:
            Fall: as `step`, with the time on that clock.
        """
        return list(self.steps(q, v, steps))

    def steps(self, q: np.ndarray, v: np.ndarray, steps: int) -> Iterator[HybridStep]:
        """`walk`, one step at a time (the steps before a Fall are kept by the caller)."""
        t = 0.0
        for k in range(steps):
            walked = self.step(q, v, t0=t, step=k)
            yield walked
            q, v, t = walked.q_next, walked.v_next, t + walked.duration

    def resample(self, record: HybridStep, step: int, rate_hz: float) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """Each phase of `record` (the walk's `step`-th) as (domain, times, states) at `rate_hz` and its
        ends, integrated again from the phase's first state at the engine's tolerance: for recordings
        and figures, where the integrator's accepted points lie too far apart."""
        t_step = record.phases[0].t_start
        phases = []
        for name, times, states in record.flows:
            grid = np.append(np.arange(times[0], times[-1], 1.0 / rate_hz), times[-1])
            solution = solve_ivp(self.flow, (times[0], times[-1]), states[0], method="DOP853", t_eval=grid,
                                 args=(self.domains[name], step, t_step), rtol=self.tolerance, atol=self.tolerance)
            phases.append((name, grid, solution.y.T))
        return phases

    def _check_clearance(self, swing: list, record: HybridStep, worst: dict) -> None:
        """Swing-foot clearance over the step (eq. 28): for each swing contact point the lowest height
        between its lift-off and its footstrike (`admissibility.swing_clearance`), from the samples
        (t, heights, domain, points) in time order; the step keeps the lowest."""
        swing.sort(key=lambda sample: sample[0])
        heights = np.array([h for _, h, _, _ in swing])  # (samples, points)
        clearances = [swing_clearance(heights[:, i]) for i in range(heights.shape[1])]
        point = int(np.argmin(clearances))
        record.swing_clearance = clearances[point]
        at = int(np.argmin(np.abs(heights[:, point] - record.swing_clearance)))
        t, _, domain, points = swing[at]
        _keep_worst(worst, clearance_check(points[point][0], record.swing_clearance), t, domain)

    def _check_phase(self, domain: Domain, t: float, y: np.ndarray, step: int, t0: float,
                     record: HybridStep, worst: dict, multipliers: np.ndarray | None = None) -> None:
        """Admissibility of the constraint multipliers at (t, y) (computed if not given)."""
        if multipliers is None:
            q, v = self._split(y)
            multipliers = self.constrained(domain, t, q, v, step, t0)[1]
        parts = split_multipliers(domain.constraints, multipliers)
        for c, wrench in zip(domain.constraints, parts):
            if isinstance(c, FrameContact):
                normal = float(wrench[2])
                record.min_normal_force = min(record.min_normal_force, normal)
                if normal > 0:
                    record.max_friction_ratio = max(record.max_friction_ratio, float(np.hypot(wrench[0], wrench[1])) / normal)
        for check in constraint_checks(domain.constraints, parts, self.ground.friction):
            _keep_worst(worst, check, t, domain.name)

    # ------------------------------------------------------------------------------ Poincaré
    def state(self, x: np.ndarray, domain: Domain | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The full state of section coordinates x in `domain` (default: the section domain)."""
        return self.dynamics.section_state(x, (domain or self.section).constraints)

    def return_map(self, x_minus: np.ndarray) -> np.ndarray:
        """Poincaré map on the section (the section domain's guard): section coordinates just before
        its reset to those just before the next one (tutorial eq. 4)."""
        return self.section_to_section(x_minus)[0]

    def section_to_section(self, x_minus: np.ndarray) -> tuple[np.ndarray, float]:
        """(next section coordinates, time between the two crossings in s) from a section state."""
        q_plus, v_plus, _ = self.reset(self.section, *self.state(x_minus))
        s = self.step(q_plus, v_plus, start=self.domains[self.section.next])
        if self.section.relabel:
            return self.robot.section_coordinates(s.q_minus, s.v_minus), s.duration
        # The section comes before the relabeling reset: walk on into the next step to reach it.
        t0 = s.duration
        s = self.step(s.q_next, s.v_next, t0=t0)
        crossing = next(p.t_end for p in s.phases if p.domain == self.section.name)
        return self.robot.section_coordinates(s.q_minus, s.v_minus), crossing

    def gait_step(self, x_minus: np.ndarray) -> HybridStep:
        """One whole step (from a relabeling reset through the next) on the orbit through the section
        state x_minus: its phases, admissibility margins and violations."""
        q_plus, v_plus, _ = self.reset(self.section, *self.state(x_minus))
        if not self.section.relabel:
            to_relabel = self.step(q_plus, v_plus, start=self.domains[self.section.next])
            q_plus, v_plus = to_relabel.q_next, to_relabel.v_next
        return self.step(q_plus, v_plus)

    def post_impact(self, x_minus: np.ndarray) -> np.ndarray:
        """Section coordinates right after the section domain's reset (the map Delta)."""
        q_plus, v_plus, _ = self.reset(self.section, *self.state(x_minus))
        return self.robot.section_coordinates(q_plus, v_plus)


class _Crossings:
    """Zero crossings of the watched events inside the solver's last step, located by Brent's method
    on the step's dense output (built on first use: it costs DOP853 three evaluations)."""

    def __init__(self, solver: DOP853, watch: Callable[[float, np.ndarray], np.ndarray], xtol: float):
        self.solver, self.watch, self.xtol = solver, watch, xtol
        self._dense = None

    def state(self, t: float) -> np.ndarray:
        """The state at time t inside the step."""
        self._dense = self._dense or self.solver.dense_output()
        return self._dense(t)

    def find(self, i: int, a: float, value_a: float, value_b: float, sign: float) -> float | None:
        """Where event i, value_a at time a and value_b at the step's end, crosses 0 in direction
        `sign` (0: either) between them, to within xtol; None if its values do not say it does. Where
        the dense output's rounding puts both ends on one side, the end nearer zero."""
        if not (sign >= 0 and value_a <= 0 <= value_b or sign <= 0 and value_a >= 0 >= value_b):
            return None
        b = self.solver.t
        if value_a == 0 or value_b == 0:
            return a if value_a == 0 else b
        try:
            return brentq(lambda s: self.watch(s, self.state(s))[i], a, b, xtol=self.xtol,
                          rtol=4 * np.finfo(float).eps)
        except ValueError:
            return a if abs(value_a) <= abs(value_b) else b


def _keep_worst(worst: dict, check: Check, t: float, domain: str) -> None:
    if check.quantity not in worst or check.margin < worst[check.quantity][0]:
        worst[check.quantity] = (check.margin, check, t, domain)
