"""The idealized hybrid model: rigid contact, instantaneous impacts (tutorial sec. 3-4, eq. 51).

The robot's domains (`bipedsim.model.domains`, declared in its robot.toml) on a cycle, in the
relabeled frame where the stance leg is 'left':

  * flow: the KKT dynamics with the domain's contacts and joint locks held (tutorial eqs. 14-18,
    22), integrated with `scipy.integrate.solve_ivp`;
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

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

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
from controllers.base import ControlInput, Controller


@dataclass
class Phase:
    """One domain's stretch of a step: start and end times, s."""

    domain: str
    t_start: float
    t_end: float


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


class HybridModel:
    """Rigid-contact walking model of a robot on a ground, driven by a controller.

    Args:
        robot: the robot (its Pinocchio model and declared domains).
        ground: slope and friction coefficient.
        controller: computes torques from the relabeled state.
        max_step_duration: a step longer than this (s) counts as a stall.
        min_hip_height: hip height above the ground (m) below which the walker has fallen.
        section: the domain whose guard is the Poincaré section (default: the relabeling one).
        rtol, atol: solve_ivp's tolerances.
    """

    def __init__(self, robot: Robot, ground: Ground, controller: Controller,
                 max_step_duration: float = 3.0, min_hip_height: float = 0.5,
                 section: str | None = None, rtol: float = 1e-11, atol: float = 1e-11):
        self.robot, self.ground, self.controller = robot, ground, controller
        self.dynamics = Dynamics(robot, ground.axes)
        self.domains = robot.domains
        self.first_domain = robot.first_domain
        if section and section not in self.domains:
            raise ModelError(f"unknown section domain '{section}'; domains: {', '.join(self.domains)}")
        self.section = self.domains[section] if section else robot.relabeling_domain
        self.max_step_duration, self.min_hip_height = max_step_duration, min_hip_height
        self.rtol, self.atol = rtol, atol
        self._kinematics = robot.model.createData()

    # ------------------------------------------------------------------------------ flow
    def _split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return y[: self.robot.nq], y[self.robot.nq:]

    def _input(self, domain: Domain, t: float, q: np.ndarray, v: np.ndarray, step: int, step_time: float) -> ControlInput:
        return ControlInput(t, q, v, "left" if step % 2 == 0 else "right", step, step_time, domain)

    def constrained(self, domain: Domain, t: float, q, v, step: int = 0, t0: float = 0.0):
        """(acceleration, multipliers) in a domain."""
        tau = self.robot.B @ self.controller.torques(self._input(domain, t, q, v, step, t - t0))
        return self.dynamics.constrained_acceleration(q, v, tau, domain.constraints)

    def flow(self, t: float, y: np.ndarray, domain: Domain, step: int = 0, t0: float = 0.0) -> np.ndarray:
        """dy/dt of y = (q, v) in a domain."""
        q, v = self._split(y)
        a, _ = self.constrained(domain, t, q, v, step, t0)
        return np.concatenate([self.robot.configuration_rate(q, v), a])

    # --------------------------------------------------------------------------- guards
    def _position(self, q: np.ndarray, frame_id: int) -> np.ndarray:
        pin.framesForwardKinematics(self.robot.model, self._kinematics, q)
        return self._kinematics.oMf[frame_id].translation

    def _offset_from_stance(self, domain: Domain, q: np.ndarray, frame_id: int) -> np.ndarray:
        """A frame's position relative to the domain's first contact (the stance contact), world axes."""
        pin.framesForwardKinematics(self.robot.model, self._kinematics, q)
        return self._kinematics.oMf[frame_id].translation - self._kinematics.oMf[domain.contacts[0].frame_id].translation

    def foot_height(self, domain: Domain, q: np.ndarray) -> float:
        """Height of the guard's contact point above the ground plane through the domain's first
        contact, m.

        Measured from the stance contact, not the world origin, so the guard depends on the joint
        coordinates alone and the return map on section coordinates is well defined off the section.
        """
        return float(self.ground.normal @ self._offset_from_stance(domain, q, domain.guard.frame_id))

    def _foot_ahead(self, domain: Domain, q: np.ndarray) -> float:
        return float(self.ground.forward @ self._offset_from_stance(domain, q, domain.guard.frame_id))

    def guard_events(self, domain: Domain, step: int, t0: float) -> tuple[Callable | None, Callable]:
        """(arming event or None, guard event) of a domain, as solve_ivp event functions."""
        g, nq = domain.guard, self.robot.nq
        if g.kind == "foot_height":
            def arm(t, y, *args):
                q = y[:nq]
                return min(self.foot_height(domain, q), self._foot_ahead(domain, q))

            def guard(t, y, *args):
                return self.foot_height(domain, y[:nq])
            guard.direction = -1.0
        elif g.kind == "joint":
            def arm(t, y, *args):
                return abs(y[g.q_index] - g.value) - g.arm_margin

            def guard(t, y, *args):
                return y[g.q_index] - g.value
            guard.direction = float(g.direction)
        else:
            arm = None

            def guard(t, y, *args):
                q, v = self._split(y)
                _, lam = self.constrained(domain, t, q, v, step, t0)
                return float(split_multipliers(domain.constraints, lam)[g.contact][2])
            guard.direction = -1.0
        guard.terminal = True
        if arm is not None:
            arm.terminal, arm.direction = True, 1.0
        return arm, guard

    def _fallen_event(self):
        def fallen(t, y, *args):
            hip = self._position(y[: self.robot.nq], self.robot.hip_frame_id)
            return float(self.ground.height(hip)) - self.min_hip_height
        fallen.terminal, fallen.direction = True, -1.0
        return fallen

    # ------------------------------------------------------------------------ swing clearance
    def _swing_points(self, domain: Domain) -> list[tuple[str, int]]:
        """(label, frame) of the contact points whose clearance the domain must keep: those of a leg it
        does not hold (none with the scuffing exemption)."""
        if self.robot.scuffing_exemption:
            return []
        return [(f"{leg} {c.name}", c.frame_id) for leg in LEGS if not domain.holds(leg)
                for c in self.robot.legs[leg].contacts]

    def _swing_extremum_events(self, frames: list[int]) -> list[Callable]:
        """Non-terminal events where a swing contact point's normal velocity vanishes: its height's
        local minima and maxima, which the clearance needs exactly (solver steps may miss a dip)."""
        nq, data = self.robot.nq, self._kinematics

        def event(frame_id: int):
            def vertical_rate(t, y, *args):
                pin.forwardKinematics(self.robot.model, data, y[:nq], y[nq:])
                velocity = pin.getFrameVelocity(self.robot.model, data, frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                return float(self.ground.normal @ velocity.linear)
            return vertical_rate
        return [event(f) for f in frames]

    def _heights(self, domain: Domain, frames: list[int], q: np.ndarray) -> np.ndarray:
        return np.array([self.ground.normal @ self._offset_from_stance(domain, q, f) for f in frames])

    # ------------------------------------------------------------------------- integration
    def _integrate(self, domain: Domain, until, y0: np.ndarray, t0: float, t_end: float, step: int, t_step: float,
                   observers: tuple[Callable, ...] = ()):
        """Integrate a domain's flow from (t0, y0) to the terminal event `until`, with non-terminal
        `observers` located on the way; a fall raises `Fall`."""
        sol = solve_ivp(self.flow, (t0, t_end), y0, method="DOP853", rtol=self.rtol, atol=self.atol,
                        events=(until, self._fallen_event(), *observers), args=(domain, step, t_step))
        if not sol.success:
            raise Fall(f"integration failed in domain '{domain.name}': {sol.message}", float(sol.t[-1]))
        if sol.t_events[1].size:
            raise Fall("hip fell below the minimum height", float(sol.t_events[1][0]))
        if not sol.t_events[0].size:
            raise Fall(f"no transition out of domain '{domain.name}' within {self.max_step_duration} s "
                       "of the step start", t_end)
        return sol, float(sol.t_events[0][0]), sol.y_events[0][0]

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
            self.controller.on_impact(self._input(domain, t, q, v_minus, step, 0.0))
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
             start: Domain | None = None, stop: Domain | None = None) -> HybridStep:
        """Integrate from the relabeled state (q, v) in domain `start` (default: the first domain of
        the cycle) through the relabeling reset, recording the state just before the reset of domain
        `stop` (default: the section domain) as the step's pre-impact state.

        Raises:
            Fall: the hip dropped below its minimum height or no transition came within the step limit.
        """
        domain, stop = start or self.first_domain, stop or self.section
        if domain is self.first_domain:  # a step starts just after a relabeling impact
            self.controller.on_footstrike(self._input(domain, t0, q, v, step, 0.0))
        t, t_end = t0, t0 + self.max_step_duration
        record = HybridStep(q, v, q, v, q, v, 0.0, 0.0)
        worst: dict[str, tuple[float, Check, float, str]] = {}
        swing: list[tuple[float, np.ndarray, str]] = []  # (t, heights of the swing contact points, domain)
        y = np.concatenate([q, v])
        while True:
            arm, guard = self.guard_events(domain, step, t0)
            points = self._swing_points(domain)
            frames = [frame for _, frame in points]
            observers = tuple(self._swing_extremum_events(frames))
            t_phase = t
            solutions = []
            if arm is not None and arm(t, y) <= 0:  # not armed yet: first integrate until it is
                sol, t, y = self._integrate(domain, arm, y, t, t_end, step, t0, observers)
                solutions.append(sol)
            sol, t, y = self._integrate(domain, guard, y, t, t_end, step, t0, observers)
            solutions.append(sol)
            record.phases.append(Phase(domain.name, t_phase, t))
            for s in solutions:
                for ti, yi in zip(s.t, s.y.T):
                    self._check_phase(domain, ti, yi, step, t0, record, worst)
                if frames:
                    samples = [(ti, yi) for ti, yi in zip(s.t, s.y.T)]
                    samples += [(ti, yi) for times, states in zip(s.t_events[2:], s.y_events[2:])
                                for ti, yi in zip(times, states)]
                    swing += [(ti, self._heights(domain, frames, yi[: self.robot.nq]), domain.name, points)
                              for ti, yi in samples]
            q_minus, v_minus = self._split(y)
            if domain.name == stop.name:
                record.q_minus, record.v_minus = q_minus, v_minus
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
                     record: HybridStep, worst: dict) -> None:
        q, v = self._split(y)
        _, lam = self.constrained(domain, t, q, v, step, t0)
        parts = split_multipliers(domain.constraints, lam)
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


def _keep_worst(worst: dict, check: Check, t: float, domain: str) -> None:
    if check.quantity not in worst or check.margin < worst[check.quantity][0]:
        worst[check.quantity] = (check.margin, check, t, domain)
