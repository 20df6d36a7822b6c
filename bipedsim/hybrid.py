"""The idealized hybrid model: rigid contact, instantaneous impacts (tutorial sec. 3-4, eq. 51).

A model's `robot.toml` declares its domains on a cycle (`[[domains]]`, schema `DOMAIN_SCHEMA`), all in
the relabeled frame where the stance leg is 'left':

  * flow: the KKT dynamics with the domain's contacts and joint locks held (tutorial eqs. 14-18,
    22), integrated with `scipy.integrate.solve_ivp`;
  * guard: a foot reaching the ground (`foot_height`: the foot's height above the stance contact's
    ground plane, moving down, armed only once the foot is ahead of the stance foot and above the
    ground: a straight-legged walker's swing foot dips below the ground near mid-stance, which the
    papers ignore), a joint reaching a value (`joint`: a knee straightening), or a contact's normal
    force vanishing (`lift_off`);
  * reset: a rigid impact onto the next domain's constraints (tutorial eqs. 43-47) or none, then the
    mirror map if the domain relabels the legs;
  * admissibility (eq. 29) checked along every phase and at every impact: normal forces, friction
    pyramids, ZMP conditions, locking torques, impulses and lift-off of released contacts.

One step runs the cycle from the domain after a relabeling reset through the next relabeling reset.
The Poincaré section is the guard of a named domain (default: the relabeling one).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from bipedsim.admissibility import Check, Violation, constraint_checks, liftoff_check
from bipedsim.dynamics import (Constraint, Dynamics, FrameContact, JointLock, contact, joint_lock,
                               split_multipliers)
from bipedsim.errors import BipedsimError, ModelError
from bipedsim.robot import LEGS, Robot
from bipedsim.schema import Field, validate
from bipedsim.terrain import Ground
from controllers.base import ControlInput, Controller

GUARDS = ("foot_height", "joint", "lift_off")

_CONTACT_SCHEMA = {
    "leg": Field(str, choices=LEGS, doc="leg of the contact, in the relabeled frame"),
    "kind": Field(str, default="point", choices=("point", "pivot", "flat", "edge"), doc="contact type"),
    "site": Field(str, default="", doc="contact site for flat and edge contacts (default: the foot site)"),
    "support": Field(list, default=[], doc="(L_a, L_b, l_a, l_b) sole extent in m for the ZMP conditions"),
    "sole_depth": Field(float, default=0.0, minimum=0.0,
                        doc="a flat contact whose site is above the contact surface (a spherical foot's "
                            "centre, an ankle in a box foot): the depth of that surface below it in m "
                            "(ground axes, moments about the point below the site); 0: the site is on the sole"),
}
_LOCK_SCHEMA = {
    "joint": Field(str, doc="joint held at rest"),
    "pushes": Field(int, default=0, minimum=-1, maximum=1, doc="sign of the admissible locking torque (0: either)"),
}
DOMAIN_SCHEMA = {
    "name": Field(str, doc="domain name"),
    "contacts": Field(list, item=dict, doc="contacts held in the domain"),
    "locks": Field(list, item=dict, default=[], doc="joints held in the domain"),
    "guard": {
        "kind": Field(str, choices=GUARDS, doc="what ends the domain"),
        "leg": Field(str, default="right", choices=LEGS, doc="foot_height: the foot that lands"),
        "joint": Field(str, default="", doc="joint: the joint that reaches `value`"),
        "value": Field(float, default=0.0, doc="joint: the value, rad or m"),
        "direction": Field(int, default=-1, minimum=-1, maximum=1, doc="joint: +1 increasing, -1 decreasing"),
        "arm_margin": Field(float, default=0.01, minimum=0.0, doc="joint: how far it must first move away"),
        "contact": Field(int, default=0, minimum=0, doc="lift_off: index of the contact that lifts"),
    },
    "impact": {
        "contacts": Field(list, item=dict, default=[], doc="contacts the impact holds (none: no impact)"),
        "locks": Field(list, item=dict, default=[], doc="joints the impact holds"),
    },
    "relabel": Field(bool, default=False, doc="swap the legs after the reset"),
    "next": Field(str, doc="the domain that follows"),
}


class Fall(BipedsimError):
    """The walker did not reach the next impact: it fell or stalled. `time` is when, in s."""

    def __init__(self, reason: str, time: float):
        super().__init__(f"{reason} at t = {time:.3f} s")
        self.reason, self.time = reason, time


@dataclass(frozen=True)
class Guard:
    """What ends a domain; see `DOMAIN_SCHEMA`."""

    kind: str
    frame_id: int = -1  # foot_height: the landing foot's frame
    q_index: int = -1  # joint
    value: float = 0.0
    direction: int = -1
    arm_margin: float = 0.0
    contact: int = 0  # lift_off


@dataclass(frozen=True)
class Domain:
    """One continuous phase of the hybrid model and the transition that ends it."""

    name: str
    constraints: tuple[Constraint, ...]
    guard: Guard
    impact: tuple[Constraint, ...] | None
    relabel: bool
    next: str

    @property
    def contacts(self) -> tuple[FrameContact, ...]:
        return tuple(c for c in self.constraints if isinstance(c, FrameContact))


def relabeling_domain(domains: dict[str, "Domain"]) -> "Domain":
    """The one domain whose reset relabels the legs (it closes a step)."""
    return next(d for d in domains.values() if d.relabel)


def build_domains(robot: Robot) -> dict[str, Domain]:
    """The domains declared in the robot's robot.toml, validated (names, joints, sites, the cycle)."""
    source = str(robot.directory / "robot.toml")
    raw_domains = robot.description["domains"]
    if not raw_domains:
        raise ModelError(f"{source}: key 'domains': the hybrid model needs at least one domain")

    def constraints(entries_contacts, entries_locks, key) -> tuple[Constraint, ...]:
        out: list[Constraint] = []
        for j, raw in enumerate(entries_contacts):
            c = _validated(raw, _CONTACT_SCHEMA, source, f"{key}.contacts[{j}].")
            support = tuple(c["support"]) if c["support"] else None
            if support is not None and len(support) != 4:
                raise ModelError(f"{source}: key '{key}.contacts[{j}].support': expected (L_a, L_b, l_a, l_b)")
            out.append(contact(robot, c["leg"], c["kind"], c["site"] or None, support, c["sole_depth"]))
        for j, raw in enumerate(entries_locks):
            lock = _validated(raw, _LOCK_SCHEMA, source, f"{key}.locks[{j}].")
            out.append(joint_lock(robot, lock["joint"], lock["pushes"]))
        return tuple(out)

    domains = {}
    for i, raw in enumerate(raw_domains):
        key = f"domains[{i}]"
        d = _validated(raw, DOMAIN_SCHEMA, source, key + ".")
        held = constraints(d["contacts"], d["locks"], key)
        if not any(isinstance(c, FrameContact) for c in held):
            raise ModelError(f"{source}: key '{key}.contacts': a domain needs at least one contact")
        g = d["guard"]
        if g["kind"] == "foot_height":
            guard = Guard("foot_height", frame_id=robot.legs[g["leg"]].frame_id)
        elif g["kind"] == "joint":
            guard = Guard("joint", q_index=robot.joint_index(g["joint"], f"{key}.guard.joint")[0], value=g["value"],
                          direction=g["direction"], arm_margin=g["arm_margin"])
        else:
            if g["contact"] >= len(held) or not isinstance(held[g["contact"]], FrameContact):
                raise ModelError(f"{source}: key '{key}.guard.contact': expected the index of one of the domain's contacts")
            guard = Guard("lift_off", contact=g["contact"])
        impact = d["impact"]
        impact_constraints = constraints(impact["contacts"], impact["locks"], key + ".impact") \
            if impact["contacts"] or impact["locks"] else None
        domains[d["name"]] = Domain(d["name"], held, guard, impact_constraints, d["relabel"], d["next"])
    for domain in domains.values():
        if domain.next not in domains:
            raise ModelError(f"{source}: domain '{domain.name}': next domain '{domain.next}' is not declared; "
                             f"domains: {', '.join(domains)}")
    relabeling = [d for d in domains.values() if d.relabel]
    if len(relabeling) != 1:
        raise ModelError(f"{source}: key 'domains': expected exactly one domain with relabel = true, got {len(relabeling)}")
    return domains


def constrained_state(robot: Robot, dynamics: Dynamics, constraints: tuple[Constraint, ...],
                      x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The full state with section coordinates x, the stance foot at the origin, and the velocities the
    section leaves open (root translation, joints outside the section) solved so that the held
    velocity components of `constraints` vanish."""
    q, v = robot.state_from_section(x)
    J, _ = dynamics.jacobian_and_drift(q, v, constraints)
    free = robot.completion_v
    v[free] -= np.linalg.lstsq(J[:, free], J @ v, rcond=None)[0]
    return q, v


def _validated(raw, schema, source: str, prefix: str) -> dict:
    try:
        return validate(raw, schema, source, prefix)
    except BipedsimError as exc:
        raise ModelError(str(exc)) from exc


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


class HybridModel:
    """Rigid-contact walking model of a robot on a ground, driven by a controller.

    Args:
        robot: the robot (its Pinocchio model and declared domains).
        ground: slope and friction coefficient.
        controller: computes torques from the relabeled state.
        max_step_duration: a step longer than this (s) counts as a stall.
        min_hip_height: hip height above the ground (m) below which the walker has fallen.
        section: the domain whose guard is the Poincaré section (default: the relabeling one).
    """

    def __init__(self, robot: Robot, ground: Ground, controller: Controller,
                 max_step_duration: float = 3.0, min_hip_height: float = 0.5,
                 section: str | None = None, rtol: float = 1e-11, atol: float = 1e-11):
        self.robot, self.ground, self.controller = robot, ground, controller
        self.dynamics = Dynamics(robot, np.column_stack([ground.forward, ground.lateral, ground.normal]))
        self.domains = build_domains(robot)
        relabeling = relabeling_domain(self.domains)
        self.first_domain = self.domains[relabeling.next]
        self.section = self.domains[section] if section else relabeling
        if section and section not in self.domains:
            raise ModelError(f"unknown section domain '{section}'; domains: {', '.join(self.domains)}")
        self.max_step_duration, self.min_hip_height = max_step_duration, min_hip_height
        self.rtol, self.atol = rtol, atol
        self._kinematics = robot.model.createData()

    # ------------------------------------------------------------------------------ flow
    def _split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return y[: self.robot.nq], y[self.robot.nq:]

    def _torques(self, t: float, q: np.ndarray, v: np.ndarray, step: int, t0: float) -> np.ndarray:
        x = ControlInput(t=t, q=q, v=v, stance="left" if step % 2 == 0 else "right", step=step, step_time=t - t0)
        return self.robot.B @ self.controller.torques(x)

    def constrained(self, domain: Domain, t: float, q, v, step: int = 0, t0: float = 0.0):
        """(acceleration, multipliers) in a domain."""
        return self.dynamics.constrained_acceleration(q, v, self._torques(t, q, v, step, t0), domain.constraints)

    def flow(self, t: float, y: np.ndarray, domain: Domain, step: int = 0, t0: float = 0.0) -> np.ndarray:
        """dy/dt of y = (q, v) in a domain."""
        q, v = self._split(y)
        a, _ = self.constrained(domain, t, q, v, step, t0)
        return np.concatenate([self.robot.configuration_rate(q, v), a])

    # --------------------------------------------------------------------------- guards
    def _position(self, q: np.ndarray, frame_id: int) -> np.ndarray:
        pin.framesForwardKinematics(self.robot.model, self._kinematics, q)
        return self._kinematics.oMf[frame_id].translation

    def foot_height(self, domain: Domain, q: np.ndarray) -> float:
        """Height of the guard's foot above the ground plane through the domain's first contact, m.

        Measured from the stance contact, not the world origin, so the guard depends on the joint
        coordinates alone and the return map on section coordinates is well defined off the section.
        """
        pin.framesForwardKinematics(self.robot.model, self._kinematics, q)
        landing = self._kinematics.oMf[domain.guard.frame_id].translation
        stance = self._kinematics.oMf[domain.contacts[0].frame_id].translation
        return float(self.ground.normal @ (landing - stance))

    def _foot_ahead(self, domain: Domain, q: np.ndarray) -> float:
        pin.framesForwardKinematics(self.robot.model, self._kinematics, q)
        landing = self._kinematics.oMf[domain.guard.frame_id].translation
        stance = self._kinematics.oMf[domain.contacts[0].frame_id].translation
        return float(self.ground.forward @ (landing - stance))

    def _guard_events(self, domain: Domain, step: int, t0: float) -> tuple[Callable | None, Callable]:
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

    def _integrate(self, domain: Domain, until, y0: np.ndarray, t0: float, t_end: float, step: int, t_step: float):
        """Integrate a domain's flow from (t0, y0) to the terminal event `until`; a fall raises `Fall`."""
        sol = solve_ivp(self.flow, (t0, t_end), y0, method="DOP853", rtol=self.rtol, atol=self.atol,
                        events=(until, self._fallen_event()), args=(domain, step, t_step))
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
            self.controller.on_impact(ControlInput(t, q, v_minus, "left" if step % 2 == 0 else "right", step, 0.0))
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
            self.controller.on_footstrike(ControlInput(t0, q, v, "left" if step % 2 == 0 else "right", step, 0.0))
        t, t_end = t0, t0 + self.max_step_duration
        record = HybridStep(q, v, q, v, q, v, 0.0, 0.0)
        worst: dict[str, tuple[float, Check, float, str]] = {}
        y = np.concatenate([q, v])
        while True:
            arm, guard = self._guard_events(domain, step, t0)
            t_phase = t
            solutions = []
            if arm is not None and arm(t, y) <= 0:  # not armed yet: first integrate until it is
                sol, t, y = self._integrate(domain, arm, y, t, t_end, step, t0)
                solutions.append(sol)
            sol, t, y = self._integrate(domain, guard, y, t, t_end, step, t0)
            solutions.append(sol)
            record.phases.append(Phase(domain.name, t_phase, t))
            for s in solutions:
                for ti, yi in zip(s.t, s.y.T):
                    self._check_phase(domain, ti, yi, step, t0, record, worst)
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
        record.q_next, record.v_next = q_plus, v_plus
        record.duration = t - t0
        record.margins = {name: margin for name, (margin, *_rest) in worst.items()}
        record.violations = [Violation(step, when, where, check.quantity, check.value, check.limit, check.margin)
                             for margin, check, when, where in worst.values() if margin <= 0]
        return record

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
        return constrained_state(self.robot, self.dynamics, (domain or self.section).constraints, x)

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
