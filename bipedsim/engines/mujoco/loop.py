"""The MuJoCo walking loop: real (soft) contact, the controller at its own rate, events from the robot's
domain table, a record per step.

One control tick at time t, every `control_period / timestep` MuJoCo steps:

  1. `mj_step1` computes kinematics, collisions and position/velocity sensors at t;
  2. the controller gets the relabeled Pinocchio state at t and the active domain, and sets `ctrl`
     (held until the next tick);
  3. `mj_step2` computes the contact forces at t (acceleration-stage sensors) and integrates;
  4. events are evaluated on the state at t: positions from step 1, contact forces from step 3, so
     nothing mixes the state before and after a step;
  5. the remaining MuJoCo steps of the control period run in C (`mj_step(..., nstep)`), or one by one
     while the armed swing foot is close to the ground (see impact alignment).

Events. Every declared contact point has its own contact sensor; its contact's onset and lift-off are
events, each with its pre-event state (`records.Event`). The loop follows the robot's domain table
(robot.toml, `bipedsim.model.domains`): the active domain's guard is an event too — a contact
point's onset (`foot_height`), a joint reaching its value (`joint`, interpolated between ticks), a
held contact's lift-off (`lift_off`) — and moves the loop to the next domain. The relabeling
domain's guard is the footstrike, which ends a step.

Footstrike: the armed swing leg's landing contact point (its guard's) reports contact. Its pre-impact
state is the contact onset: the point's collision geom `ONSET_PENETRATION` into the floor, the moment
before any contact force acts on it. (The hybrid model's section, swing-foot height above the stance
foot = 0, comes a fraction of a millisecond later: MuJoCo's stance foot sinks into the soft floor.)
A control tick follows the onset at once (the landing starts a new control period, as it would for an
event-triggered controller). Its MuJoCo step, the one after the onset, still has the old stance's
torques; the contact sensor reports the landing after it, and the new stance's torques act from the
next tick: one MuJoCo step after the onset at every footstrike, whatever the control period and
wherever in it the onset falls. (A delay that varied with that, up to a control period, made the walks
of compass-symmetry-flat, 1 ms, and compass3d-routhian-flat, 2 ms, jitter instead of converging.)
The controller then gets
`on_impact` with the pre-impact state and `on_footstrike` with the state the hybrid model's rigid
footstrike gives it (its impact, then the relabeling): a controller's event-based update (the HZD
deadbeat correction) is the same function of the pre-impact state on both engines. MuJoCo's own
post-impact state, once the soft impact has settled, is the step record's.

Impact alignment: a time-stepping simulator starts a contact at the first step that finds the foot
below the ground, with a penetration anywhere between 0 and (impact speed x timestep). That jitter
makes the step-to-step map rough, and the walker never settles on its limit cycle to better than
the jitter. So, like any event-locating integrator, the loop retakes the one MuJoCo step in which
the landing foot enters the floor, shorter (regula falsi on its length), until it ends with the foot
`ONSET_PENETRATION` deep: that state is the footstrike's pre-impact state. Every impact then starts
from the same contact condition and the return map is smooth in the state. The physics (MuJoCo's soft
contact) is unchanged. A landing is aligned once: the step after the aligned one is MuJoCo's own.
(Aligning it again, when rounding left the foot a hair above the onset, took a zero-length step that
let the new stance's torques act one control period early at some footstrikes of a walk, never at a
pre-impact start: on the five-link biped the walk's steps and the return map `analyze` linearizes
then differed by up to 0.27 in the section's rates; models/five_link/README.md.) With alignment off, the
onset is extrapolated from the last contact-free state instead.

Swing foot. Its contact stays on: touching the floor before the footstrike is a scuff, counted in
the step record with the swing foot's clearance. Only robots with the scuffing exemption
(straight-legged compass walkers, robot.toml) have it switched off from the moment the former stance
foot leaves the ground until the swing foot has passed the stance foot and is above the ground, as
the papers assume; then it is armed.

Faults end the walk as a fall at the control tick where the loop finds them, with the steps walked so
far: a controller's numerical failure (`controllers.base.NUMERICAL_FAILURES`: a singular matrix, a
Newton solve that did not converge) or a torque that is not finite (it never reaches `ctrl`), a MuJoCo
warning (a blow-up of the integrator: its automatic reset to the keyframe is off, so state and clock
stay where it happened) and an interruption (`run(interrupted=...)`, e.g. SIGINT).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable

import mujoco
import numpy as np
from scipy.optimize import brentq

from bipedsim.dynamics.admissibility import swing_clearance
from bipedsim.dynamics.constrained import Dynamics
from bipedsim.engines.mujoco.records import (
    JOINT,
    LIFT_OFF,
    ONSET,
    PUSH,
    Event,
    RunResult,
    StepAccumulator,
    StepRecord,
    StopRules,
    Trajectory,
)
from bipedsim.engines.mujoco.disturbances import Disturbances
from bipedsim.engines.mujoco.scene import CLEARANCE_SENSOR, LOCK_EQUALITY, compile_scene, control_substeps
from bipedsim.errors import Fall, ModelError
from bipedsim.model.constraints import JointLock
from bipedsim.model.domains import LEGS, Domain, other_leg
from bipedsim.model.robot import Robot
from bipedsim.model.sources import FLOOR_GEOM
from bipedsim.model.terrain import BEHIND_M, FLAT_REACH_M, Ground
from controllers.base import NUMERICAL_FAILURES, ControlInput, Controller, excessive_torque, non_finite_torque

ONSET_PENETRATION = 1e-9
"""Depth (m) of the landing foot in the floor at the end of the aligned impact step: so small that
any step ending with the foot in the floor overshoots it."""

ONSET_TOLERANCE = 1e-12
"""How exactly (m) an aligned step lands the foot at ONSET_PENETRATION."""

ONSET_ATTEMPTS = 8
"""Most retries of the aligned step's length."""

NEAR_GROUND = 0.02
"""Height (m) of the armed swing foot below which the loop steps MuJoCo one step at a time."""

WARNING_CHECK = 10
"""MuJoCo's warning counters are read every this many control ticks, and when a run ends."""

SETTLED = 0.02
"""The impact has settled when the landing foot's normal speed is below this fraction of its speed at the strike."""

_CORNERS = {int(mujoco.mjtGeom.mjGEOM_SPHERE): None,
            int(mujoco.mjtGeom.mjGEOM_BOX): np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)}
"""Contact geoms the loop can measure on a terrain: a box's corners in units of its half sizes."""

_WARNINGS = [w.name for w in mujoco.mjtWarning.__members__.values() if w.name != "mjNWARNING"]


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """Evenly spaced indices as the slice that selects them (a view of the array it indexes), else
    the indices themselves."""
    if len(indices) > 1 and (np.diff(indices) == indices[1] - indices[0]).all() and indices[1] > indices[0]:
        return slice(int(indices[0]), int(indices[-1]) + 1, int(indices[1] - indices[0]))
    return indices


def _not_interrupted() -> None:
    """A run nobody interrupts (`Simulation.run`'s default)."""


class Simulation:
    """The MuJoCo loop for one robot, ground and controller.

    Args:
        robot: the robot; its scene is compiled with the ground applied.
        ground: slope, friction and terrain (a run's, not an analysis's).
        controller: gets relabeled Pinocchio states, returns actuator torques.
        control_period: controller period, s; a whole multiple of the timestep.
        timestep: MuJoCo timestep, s; None keeps the model's.
        stop: fall and stall rules.
        align_impacts: shorten the MuJoCo step in which a foot lands (see module doc).
        section: the domain whose guard is the Poincaré section of `return_map` (default: the
            relabeling one, the footstrike).
        disturbances: what a disturbed walk changes (`disturbances.Disturbances`): a push, the simulated
            body, the actuators, the state the controller sees.
    """

    def __init__(self, robot: Robot, ground: Ground, controller: Controller, control_period: float,
                 timestep: float | None = None, stop: StopRules = StopRules(), align_impacts: bool = True,
                 section: str | None = None, disturbances: Disturbances = Disturbances()):
        self.robot, self.ground, self.controller, self.stop = robot, ground, controller, stop
        self.align_impacts = align_impacts
        self.model = compile_scene(robot, ground, timestep, disturbances.actuation)
        # A blow-up (a NaN, infinite or huge qpos, qvel or qacc) must not reset the state and the clock to
        # the keyframe, as MuJoCo does by default: the loop ends the walk there as a fall (`_fall`).
        self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
        self.data = mujoco.MjData(self.model)
        self.timestep = float(self.model.opt.timestep)
        self.substeps = control_substeps(control_period, self.timestep)
        self.dynamics = Dynamics(robot)
        self._impact_dynamics = Dynamics(robot, ground.axes)  # the rigid footstrike, as the hybrid model's
        self.section = robot.domains[section] if section else robot.relabeling_domain
        self.ids = robot.mujoco_indices(self.model)
        self.push = push = disturbances.push
        if push is not None:
            self._push_body = self._target_body(push.target, "a push")
        if disturbances.mismatch is not None:
            disturbances.mismatch.apply(self.model, self._target_body(disturbances.mismatch.target, "a mismatch"))
        self.observer = None if disturbances.sensing is None else disturbances.sensing.observer(self.model)
        self._points = self.ids.contact_points
        self._leg_points = {leg: self.ids.of_leg(leg) for leg in LEGS}
        self._found_adr = _as_slice(self.ids.sensor_adr)  # a view, not a copy, when the sensors are evenly spaced
        self._floor = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
        self._terrain = ground.terrain
        if self._terrain is not None and any(self.model.geom_type[g] not in _CORNERS for g in self.ids.geom):
            raise ModelError(f"{robot.source.path}: a terrain needs contact geoms that are spheres or boxes (the "
                             "loop measures their depth from the terrain's height under their lowest points)")
        self._contact_flags = [(int(self.model.geom_contype[g]), int(self.model.geom_conaffinity[g]))
                               for g in self.ids.geom]
        self._clearance = None if self._terrain is not None else {leg: self._clearance_slice(leg) for leg in LEGS}
        self._fromto = np.zeros(6)
        self._scratch = mujoco.MjData(self.model)  # kinematics of extrapolated states
        self._state_spec = int(mujoco.mjtState.mjSTATE_INTEGRATION)
        self._saved_state = np.zeros(mujoco.mj_stateSize(self.model, self._state_spec))
        self._root_dofs = robot.root_translation_dofs
        self._velocity = np.zeros(6)
        self._normal = tuple(ground.normal.tolist())
        self._warnings = self.data.warning.number  # a live view of MuJoCo's warning counters
        self._cos_max_tilt = math.cos(stop.max_torso_tilt)
        self._interrupted: Callable[[], str | None] = _not_interrupted
        self._locks, self._lock_ids = self._lock_equalities()

    def _lock_equalities(self) -> tuple[dict[tuple[str, str], tuple[np.ndarray, np.ndarray, np.ndarray]], np.ndarray]:
        """Per (domain, physical stance leg): the ids of the joint equalities (`scene.LOCK_EQUALITY`) that
        hold the joints the domain locks, those joints' qpos addresses, and where each is held: the
        value of a joint guard on it (a knee latches straight, 0), else NaN (where it is as it locks).
        Then the ids of all of them ({} and none for a robot without locks)."""
        m, robot = self.model, self.robot
        latch = {d.guard.joint: d.guard.value for d in robot.domains.values() if d.guard.kind == "joint"}
        locks = {}
        for domain in robot.domains.values():
            joints = [c.joint for c in domain.constraints if isinstance(c, JointLock)]
            held_at = np.array([latch.get(j, math.nan) for j in joints])
            for stance in LEGS:
                physical = joints if stance == "left" else [robot.mirror_joint(j) for j in joints]
                eq = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"{LOCK_EQUALITY}_{j}") for j in physical]
                adr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in physical]
                locks[domain.name, stance] = np.array(eq, dtype=int), np.array(adr, dtype=int), held_at
        ids = np.unique(np.concatenate([eq for eq, _, _ in locks.values()])).astype(int)
        return (locks if len(ids) else {}), ids

    def _hold_locks(self, domain: Domain, stance: str) -> None:
        """Switch on the equalities of the joints `domain` locks, each holding its joint at its latch
        value or where it is as it locks, and switch off the others (released joints)."""
        if not self._locks:
            return
        eq, adr, held_at = self._locks[domain.name, stance]
        m, d = self.model, self.data
        newly = d.eq_active[eq] == 0
        target = np.where(np.isnan(held_at), d.qpos[adr], held_at)
        m.eq_data[eq[newly], 0] = (target - m.qpos0[adr])[newly]  # MuJoCo holds q - qpos0 = data[0]
        d.eq_active[self._lock_ids] = 0  # the robot's own equalities, if any, keep their state
        d.eq_active[eq] = 1

    def _target_body(self, target: str, what: str) -> int:
        """The body of the robot's hip or torso site (a disturbance's target)."""
        site = self.ids.torso_site if target == "torso" else self.ids.hip_site
        if site is None:
            raise ModelError(f"{self.robot.source.path}: {what} on the torso needs a torso site; robot "
                             f"'{self.robot.name}' has none (target the hip)")
        return int(self.model.site_bodyid[site])

    # ------------------------------------------------------------------------- state
    def _point_index(self, physical_leg: str, point: str) -> int:
        """Position in the contact-point arrays of a physical leg's contact point."""
        return next(int(i) for i in self._leg_points[physical_leg] if self._points[i].name == point)

    def set_state(self, q: np.ndarray, v: np.ndarray, stance: str = "left", landing: str | None = None) -> None:
        """Place the robot at the Pinocchio state (q, v) (physical leg labels) at time 0, as the loop
        finds it at a footstrike: moved along the ground normal so that the landing foot's collision
        geom (or, without one, the stance foot's) is `ONSET_PENETRATION` into the floor, and with the
        root velocity re-solved so that the stance foot's contact point is at rest (a rolling foot,
        not a pinned foot site)."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = self.robot.qpos_from_pin(q)
        d.qvel[:] = self.robot.qvel_from_pin(q, v)
        mujoco.mj_kinematics(m, d)
        touching = self._landing_geom(landing or stance)
        self.robot.translate_root(d.qpos, (self._geom_depth(d, touching) - ONSET_PENETRATION) * self.ground.normal)
        mujoco.mj_kinematics(m, d)
        stance_geom = self.ids.geom[self._leg_points[stance][0]]
        self._geom_depth(d, stance_geom)  # leaves the stance foot's closest point in self._fromto[3:]
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jac(m, d, jacp, None, self._fromto[3:].copy(), m.geom_bodyid[stance_geom])
        root = self._root_dofs
        d.qvel[root] -= np.linalg.lstsq(jacp[:, root], jacp @ d.qvel, rcond=None)[0]

    def _landing_geom(self, physical_leg: str) -> int:
        """The collision geom of the contact point with which `physical_leg` lands (the relabeling guard's)."""
        return int(self.ids.geom[self._point_index(physical_leg, self.robot.relabeling_domain.guard.point)])

    def _geom_depth(self, d: mujoco.MjData, geom: int) -> float:
        """How deep a collision geom is in the floor, m (negative: above it), for the kinematics in
        `d`; its closest point to the floor is left in self._fromto[3:].

        On a terrain (whose heightfield `mj_geomDistance` cannot measure), the deepest of the geom's
        candidate lowest points below the terrain's height under it, along the ground normal: a
        sphere's below its centre, a box's corners. Exact on the flat stretches; where the ground is
        rough, within (size)² / correlation length."""
        if self._terrain is None:
            return -mujoco.mj_geomDistance(self.model, d, self._floor, geom, 1.0, self._fromto)
        normal, size = self.ground.normal, self.model.geom_size[geom]
        if self.model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_SPHERE:
            points = (d.geom_xpos[geom] - size[0] * normal)[None, :]
        else:
            points = d.geom_xpos[geom] + (_CORNERS[int(self.model.geom_type[geom])] * size) @ d.geom_xmat[geom].reshape(3, 3).T
        depths = self.ground.terrain.height_at(points @ self.ground.forward, points @ self.ground.lateral) - points @ normal
        deepest = int(np.argmax(depths))
        self._fromto[3:] = points[deepest]
        return float(depths[deepest])

    def pin_state(self, qpos: np.ndarray, qvel: np.ndarray, stance: str) -> tuple[np.ndarray, np.ndarray]:
        """Relabeled (stance = 'left') Pinocchio state of a MuJoCo state with the given physical stance.

        The result may share memory with the arguments: pass copies, not `mjData` arrays.
        """
        if self.robot.same_coordinates:
            q, v = qpos, qvel
        else:
            q, v = self.robot.q_from_mujoco(qpos), self.robot.v_from_mujoco(qpos, qvel)
        if stance == "right":
            q, v = self.robot.mirror.q(q), self.robot.mirror.v(v)
        return q, v

    def _section_of(self, qpos: np.ndarray, qvel: np.ndarray, stance: str) -> np.ndarray:
        return self.robot.section_coordinates(*self.pin_state(qpos.copy(), qvel.copy(), stance))

    def _enable_contact(self, leg: str, enabled: bool) -> None:
        for i in self._leg_points[leg]:
            geom = self.ids.geom[i]
            contype, conaffinity = self._contact_flags[i] if enabled else (0, 0)
            self.model.geom_contype[geom], self.model.geom_conaffinity[geom] = contype, conaffinity

    # -------------------------------------------------------------------------- runs
    def run(self, q0: np.ndarray, v0: np.ndarray, steps: int, *, pre_impact: bool = False,
            start: Domain | None = None, until: Domain | None = None, record_every: int = 0,
            progress: Callable[[int], None] | None = None,
            interrupted: Callable[[], str | None] | None = None) -> RunResult:
        """Walk `steps` steps from the relabeled state (q0, v0) with the left leg in stance.

        Args:
            q0, v0: initial state; just after an impact (both feet on the ground, the right one about
                to lift off), or, with `pre_impact`, just before the right foot strikes: that first
                impact starts the first step and is not itself a step.
            start: the domain the run starts in (default: the first domain, or with `pre_impact` the
                relabeling one); for a state at another domain's guard, the domain after that one.
            until: end the run at the first guard event of this domain (a Poincaré section), if it
                comes before the steps are walked.
            record_every: keep every n-th control tick in the trajectory (0: keep none).
            progress: called with the number of completed steps after each footstrike.
            interrupted: read every WARNING_CHECK control ticks; what it returns once the run must stop
                (e.g. 'SIGINT') ends the walk there as a fall, 'interrupted (SIGINT)'.
        """
        robot = self.robot
        self._interrupted = interrupted or _not_interrupted
        start = start or (robot.relabeling_domain if pre_impact else robot.first_domain)
        self.set_state(q0, v0, "left", "right" if pre_impact else None)
        self.controller.reset()
        if self.observer is not None:
            self.observer.reset()
        wall = time.perf_counter()
        try:
            records, events, fall = self._walk(steps, pre_impact, start, until, record_every, progress)
        finally:
            for leg in LEGS:
                self._enable_contact(leg, True)
            self.model.opt.timestep = self.timestep
        return RunResult(
            steps=records, events=events, fell=fall is not None, fall_reason=None if fall is None else str(fall),
            fall_time=None if fall is None else fall.time,
            sim_time=float(self.data.time), wall_time=time.perf_counter() - wall,
            trajectory=self._trajectory if record_every else None,
        )

    def return_map(self, x: np.ndarray) -> np.ndarray:
        """Poincaré map on the section (the section domain's guard), on MuJoCo: section coordinates
        just before its event to those just before the next one.

        Raises:
            Fall: the walker fell or stalled on the way.
        """
        return self.section_to_section(x)[0]

    def section_to_section(self, x: np.ndarray, record_every: int = 0) -> tuple[np.ndarray, float, RunResult]:
        """(next section coordinates, time between the two section events in s, the run) from a
        section state: one step from the footstrike, or from another domain's guard through the
        footstrike to that guard again (its trajectory kept every `record_every` ticks, as `run`)."""
        q, v = self.section_state(x)
        if self.section.relabel:
            result = self.run(q, v, 1, pre_impact=True, record_every=record_every)
        else:
            result = self.run(q, v, 2, start=self.robot.domains[self.section.next], until=self.section,
                              record_every=record_every)
        if result.fell:
            raise Fall(result.fall_reason, result.sim_time)
        if self.section.relabel:
            return result.steps[0].pre_impact, result.steps[0].period, result
        event = next((e for e in result.events if e.guard_of == self.section.name), None)
        if event is None:
            raise Fall(f"no guard event of domain '{self.section.name}' within two steps", result.sim_time)
        return event.state, event.time, result

    def section_state(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The relabeled state of section coordinates x at the section domain's guard
        (`Dynamics.section_state` with that domain's constraints)."""
        return self.dynamics.section_state(x, self.section.constraints)

    def _walk(self, n_steps: int, pre_impact: bool, domain: Domain, until: Domain | None, record_every: int, progress):
        """The loop, from domain `domain`. Returns (step records, events, None), or (the records and
        events so far, the Fall that ended it)."""
        m, d, robot, controller = self.model, self.data, self.robot, self.controller
        sensordata, site_xpos, ctrl = d.sensordata, d.site_xpos, d.ctrl
        normal, forward = self.ground.normal, self.ground.forward
        nx, ny, nz = self._normal
        sites, geoms, found_adr = self.ids.site, self.ids.geom, self._found_adr
        hip_site, substeps_after_tick = self.ids.hip_site, self.substeps - 1
        mirror_u = robot.mirror.u
        exempt = robot.scuffing_exemption
        relabeling = robot.relabeling_domain
        # Per physical swing leg: its contact points, the landing one among them (the footstrike's)
        # and its position in that list; the stance leg's foot.
        landing_of = {leg: self._point_index(leg, relabeling.guard.point) for leg in LEGS}
        landing_slot = {leg: list(self._leg_points[leg]).index(landing_of[leg]) for leg in LEGS}
        foot_of = {leg: int(self._leg_points[leg][0]) for leg in LEGS}
        force_adr = {leg: [int(self.ids.sensor_adr[i]) for i in self._leg_points[leg]] for leg in LEGS}
        self._trajectory = Trajectory(self.ids.sensor_adr.tolist())
        for leg in LEGS:
            self._enable_contact(leg, True)

        # Leg roles: the stance leg carries the robot; the other is 'lifting' (the former stance foot,
        # on the ground until it leaves it), 'swing' (in the air) or 'armed' (ahead of the stance
        # foot and above the ground: its next contact is the footstrike). A post-impact start has
        # the right foot lifting off; a pre-impact start has it armed and about to strike: that
        # impact begins step 0 and makes no record. A start in another domain (at the guard of the
        # one before it) has it lifting when the domain holds it, else swinging.
        stance = "left"
        if pre_impact:
            role = "armed"
        elif domain is robot.first_domain or domain.holds("right"):
            role = "lifting"
        else:
            role = "swing"
            if exempt:
                self._enable_contact("right", False)
        records: list[StepRecord] = []
        events: list[Event] = []
        initial_strike = pre_impact
        self._hold_locks(domain, stance)
        mujoco.mj_forward(m, d)
        # The post-impact state of the first step is the initial state (post-impact start) or is
        # taken when the initial impact has settled.
        step = StepAccumulator(0.0, site_xpos[hip_site].copy(), len(robot.section_names), np.inf)
        # The landing foot's contact onset (t, qpos, qvel), from an aligned step; and, should there be
        # none, (t, qpos, qvel, qacc): the last state at which the armed swing foot was clear of the ground.
        onset = (0.0, d.qpos.copy(), d.qvel.copy()) if pre_impact else None
        clear = None
        tick = 0
        peak_u = np.zeros(robot.nu)  # running max of each actuator's |ctrl| over the step
        last_swing_height = math.inf
        stop = self.stop
        max_torque_squared = stop.max_torque ** 2
        terrain = self._terrain
        torso = self.ids.torso_site
        found_before = sensordata[found_adr] > 0
        previous = None  # (t, qpos, qvel, qacc, q) of the last control tick of this step
        joint_armed = False
        push, observer = self.push, self.observer
        push_from = push_until = math.inf  # the push's window, once its step has begun
        d.xfrc_applied[:] = 0.0  # a run that ended during a push leaves it applied
        while True:
            mujoco.mj_step1(m, d)
            t = d.time
            swing = other_leg(stance)
            swing_points, landing = self._leg_points[swing], landing_of[swing]
            qpos, qvel = d.qpos.copy(), d.qvel.copy()
            q, v = self.pin_state(qpos, qvel, stance)
            q_seen, v_seen = (q, v) if observer is None else self.pin_state(*observer.observe(qpos, qvel), stance)
            try:
                u = controller.torques(ControlInput(t, q_seen, v_seen, stance, len(records), t - step.start_time, domain))
            except NUMERICAL_FAILURES as exc:
                return records, events, self._controller_fall(f"controller failed: {exc}", t, step.start_time)
            u_squared = u.dot(u)
            if not math.isfinite(u_squared):  # a NaN or infinite torque never reaches MuJoCo
                return records, events, self._controller_fall(non_finite_torque(robot, u, stance), t, step.start_time)
            if u_squared > max_torque_squared and np.abs(u).max() > stop.max_torque:
                return records, events, self._controller_fall(excessive_torque(robot, u, stance, stop.max_torque), t,
                                                              step.start_time)
            ctrl[:] = mirror_u(u) if stance == "right" else u
            if push_from <= t < push_until:  # held over the control period, like the torques
                if not d.xfrc_applied[self._push_body].any():
                    events.append(Event(PUSH, f"{push.target} {push.impulse_Ns:g} N s at {push.direction_deg:g} deg",
                                        t, len(records), robot.section_coordinates(q, v)))
                d.xfrc_applied[self._push_body, :3] = push.force
            elif push_from < t:
                d.xfrc_applied[self._push_body, :3] = 0.0
                push_from = push_until = math.inf
            # The swing contact points' heights above the floor at t (kinematics of mj_step1).
            heights = self._swing_heights(d, swing) if role in ("swing", "armed") else None
            # Landing soon: armed, low (above the floor itself: the stance foot sinks into the soft
            # floor) and coming down. Then every MuJoCo step is checked for alignment, until the landing
            # has its onset: a landing is aligned once. Not again after its aligned step, nor at a
            # pre-impact start, whose `set_state` put it at its onset: aligning it again would let
            # rounding (a hair above or below the onset) choose between two different first steps.
            near_ground = False
            if role == "armed" and onset is None:
                swing_height = site_xpos[sites[landing]] @ normal if terrain is None \
                    else self.ground.height(site_xpos[sites[landing]])
                near_ground = swing_height < NEAR_GROUND and swing_height < last_swing_height
                last_swing_height = swing_height
            # Contact forces at t (sensordata), then integration to t + dt, or to the landing.
            if near_ground:
                aligned = self._step2(int(geoms[landing]))
                if aligned is not None:
                    onset = aligned
            else:
                mujoco.mj_step2(m, d)

            found = sensordata[found_adr] > 0
            struck = False
            if role == "armed" and found[landing] and (onset or clear) is not None:
                step.peak_torques = peak_u.copy()
                onset = onset or self._extrapolate_to_onset(clear, int(geoms[landing]))
                record, hip_W, landing_speed = self._footstrike(onset, stance, len(records), step)
                events.append(Event(ONSET, self._name(landing), onset[0], -1 if initial_strike else len(records),
                                    record.pre_impact, guard_of=relabeling.name))
                q_minus, v_minus = self.pin_state(onset[1].copy(), onset[2].copy(), stance)
                try:
                    controller.on_impact(ControlInput(onset[0], q_minus, v_minus, stance, len(records),
                                                      onset[0] - step.start_time, relabeling))
                except NUMERICAL_FAILURES as exc:
                    return records, events, self._controller_fall(f"controller failed at the footstrike: {exc}", t,
                                                                  step.start_time)
                domain, joint_armed, struck = robot.domains[relabeling.next], False, True
                if not initial_strike:
                    records.append(record)
                try:
                    controller.on_footstrike(ControlInput(onset[0], *self._rigid_post_impact(q_minus, v_minus), swing,
                                                          len(records), 0.0, domain))
                except NUMERICAL_FAILURES as exc:
                    return records, events, self._controller_fall(f"controller failed after the footstrike: {exc}",
                                                                  t, step.start_time)
                if not initial_strike:
                    if progress:
                        progress(len(records))
                    if len(records) >= n_steps:
                        return records, events, self._fall(t, step.start_time, check_warnings=True)
                    if push is not None and len(records) == push.step:
                        push_from, push_until = push.window(record.time, record.period)
                initial_strike, near_ground = False, False
                stance, role, last_swing_height = swing, "lifting", math.inf
                self._hold_locks(domain, stance)
                step = StepAccumulator(record.time, hip_W, len(robot.section_names), landing_speed * SETTLED)
                peak_u[:] = 0.0
                clear = onset = None
                # The landing point's onset is the footstrike's; any other contact that changed by now (the
                # former stance foot may leave the floor within the MuJoCo step after the onset) is the
                # new step's, recorded at the next tick.
                found_before = found_before.copy()
                found_before[landing] = found[landing]
            else:
                if role == "armed" and near_ground and onset is None:
                    clear = (t, qpos, qvel, d.qacc.copy())
                elif role == "lifting" and not found[swing_points].any():  # the former stance foot has left the ground
                    role = "swing"
                    if exempt:
                        self._enable_contact(swing, False)
                    step.double_support = t - step.start_time
                new_events = []
                if found.tobytes() != found_before.tobytes():  # cheaper than any() of an elementwise != (every tick)
                    new_events = self._contact_events(found, found_before, previous, t, qpos, qvel, stance, role,
                                                      len(records), step)
                    events += new_events
                    found_before = found
                guard_event = self._guard_event(domain, new_events, previous, t, qpos, qvel, q, stance,
                                                len(records), joint_armed)
                if guard_event is not None:
                    if guard_event.kind == JOINT:
                        events.append(guard_event)
                    else:  # the contact event this tick recorded is the guard's
                        events[len(events) - len(new_events) + new_events.index(guard_event)] = \
                            dataclasses.replace(guard_event, guard_of=domain.name)
                    if domain is until:
                        return records, events, None
                    domain, joint_armed = robot.domains[domain.next], False
                    self._hold_locks(domain, stance)
                elif domain.guard.kind == "joint" and not joint_armed:
                    joint_armed = abs(q[domain.guard.q_index] - domain.guard.value) > domain.guard.arm_margin
            if role != "lifting":  # single support
                # The sensors give the force each contact point exerts on the floor (world axes); the
                # floor's on the foot is its opposite. Scalars: this runs every control tick.
                fx = fy = fz = 0.0
                for adr in force_adr[stance]:
                    fx, fy, fz = fx - sensordata[adr + 1], fy - sensordata[adr + 2], fz - sensordata[adr + 3]
                f_normal = fx * nx + fy * ny + fz * nz
                if f_normal < step.min_normal_force:
                    step.min_normal_force = f_normal
                if f_normal > 0:
                    ratio = math.sqrt(max(fx * fx + fy * fy + fz * fz - f_normal * f_normal, 0.0)) / f_normal
                    if ratio > step.max_friction_ratio:
                        step.max_friction_ratio = ratio
                if step.settle_speed is not None and self._normal_speed(sites[foot_of[stance]]) < step.settle_speed:
                    # The impact has settled: this is MuJoCo's post-impact state (the step's record).
                    step.post_impact, step.settle_speed = robot.section_coordinates(q, v), None
                    if not records and not pre_impact:  # a post-impact start: no footstrike began this step
                        try:
                            controller.on_footstrike(ControlInput(t, q, v, stance, 0, t - step.start_time, domain))
                        except NUMERICAL_FAILURES as exc:
                            return records, events, self._controller_fall(
                                f"controller failed after the footstrike: {exc}", t, step.start_time)
                if heights is not None and not struck:
                    step.swing_heights.append(heights)
                if role == "swing" and (site_xpos[sites[landing]] - site_xpos[sites[foot_of[stance]]]) @ forward > 0:
                    heights = self._swing_heights(d, swing) if heights is None else heights
                    if heights[landing_slot[swing]] > 0:
                        role = "armed"
                        if exempt:
                            self._enable_contact(swing, True)
            np.maximum(peak_u, np.abs(ctrl), out=peak_u)

            # Falls: cheap tests every tick; `_fall` says which and why.
            if (site_xpos[hip_site] @ normal if terrain is None else self._above_terrain(site_xpos[hip_site])) \
                    < stop.min_hip_height or t - step.start_time > stop.max_step_duration \
                    or (torso is not None and d.site_xmat[torso][2::3] @ normal < self._cos_max_tilt) \
                    or (tick % WARNING_CHECK == 0 and (self._warnings.any() or self._interrupted())) or not t == t:
                return records, events, self._fall(t, step.start_time, check_warnings=True)
            if record_every and tick % record_every == 0:
                self._trajectory.add(t, qpos, qvel, d, domain.name, stance, controller.virtual_constraints(q, v))
            previous = None if struck else (t, qpos, qvel, d.qacc.copy(), q)
            tick += 1
            if not substeps_after_tick:
                continue
            if near_ground and self.align_impacts:
                # Until the landing's onset; a control tick follows it at once (module doc), so none
                # after an onset this tick's own step reached.
                for _ in range(substeps_after_tick if onset is None else 0):
                    mujoco.mj_step1(m, d)
                    onset = self._step2(int(geoms[landing]))
                    if onset is not None:
                        break
            else:
                mujoco.mj_step(m, d, nstep=substeps_after_tick)

    def _above_terrain(self, p_W: np.ndarray) -> float:
        """A point's height above the terrain, m; -inf where the terrain does not reach (a fall)."""
        if not self._terrain.covers(p_W @ self.ground.forward, p_W @ self.ground.lateral):
            return -math.inf
        return self.ground.height(p_W)

    def _clearance_slice(self, leg: str) -> slice:
        """Where sensordata holds the distances from the floor to a leg's contact geoms
        (`scene.CLEARANCE_SENSOR`), in the order of its contact points."""
        names = [f"{CLEARANCE_SENSOR}_{mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, int(self.ids.geom[i]))}"
                 for i in self._leg_points[leg]]
        adr = [int(self.model.sensor_adr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SENSOR, n)]) for n in names]
        if adr != list(range(adr[0], adr[0] + len(adr))):
            raise ModelError(f"{self.robot.source.path}: the clearance sensors of the {leg} leg are not consecutive")
        return slice(adr[0], adr[0] + len(adr))

    def _swing_heights(self, d: mujoco.MjData, leg: str) -> np.ndarray:
        """Heights above the floor of a leg's contact geoms (their distance to it), m, for the
        kinematics of the last `mj_step1`: the clearance sensors', or on a terrain `_geom_depth`'s."""
        if self._clearance is not None:
            return d.sensordata[self._clearance[leg]].copy()
        return np.array([-self._geom_depth(d, int(self.ids.geom[i])) for i in self._leg_points[leg]])

    # ------------------------------------------------------------------------- events
    def _name(self, i: int) -> str:
        point = self._points[i]
        return f"{point.leg} {point.name}"

    def _contact_events(self, found, found_before, previous, t, qpos, qvel, stance: str, role: str, step_index: int,
                        step: StepAccumulator) -> list[Event]:
        """Onsets and lift-offs of the contact points whose contact changed at this tick (the
        footstrike's own onset is recorded with its step); a swing point's onset is a scuff."""
        swing, new = other_leg(stance), []
        for i in np.flatnonzero(found != found_before):
            if found[i]:
                scuff = self._points[i].leg == swing and role == "swing"
                step.scuffs += scuff
                when, qpos_e, qvel_e = self._extrapolate_to_onset(previous, int(self.ids.geom[i])) \
                    if previous is not None else (t, qpos, qvel)
                new.append(Event(ONSET, self._name(i), when, step_index, self._section_of(qpos_e, qvel_e, stance),
                                 scuff=bool(scuff)))
            else:
                when, qpos_e, qvel_e = previous[:3] if previous is not None else (t, qpos, qvel)
                new.append(Event(LIFT_OFF, self._name(i), when, step_index, self._section_of(qpos_e, qvel_e, stance)))
        return new

    def _guard_event(self, domain: Domain, new_events: list[Event], previous, t, qpos, qvel, q,
                     stance: str, step_index: int, joint_armed: bool) -> Event | None:
        """The active domain's guard event at this tick, if it fires (the footstrike is handled by the
        loop): one of this tick's contact events (a contact point's onset, a held contact's lift-off),
        or an armed joint crossing its value (a new event)."""
        g = domain.guard
        if domain.relabel and g.kind == "foot_height":
            return None
        physical = {"left": stance, "right": other_leg(stance)}
        if g.kind == "foot_height" or g.kind == "lift_off":
            leg, point, kind = (g.leg, g.point, ONSET) if g.kind == "foot_height" else \
                (domain.constraints[g.contact].leg, domain.constraints[g.contact].point, LIFT_OFF)
            what = self._name(self._point_index(physical[leg], point))
            return next((e for e in new_events if e.kind == kind and e.what == what), None)
        if g.kind == "joint" and joint_armed and previous is not None:
            before, now = g.direction * (previous[4][g.q_index] - g.value), g.direction * (q[g.q_index] - g.value)
            if before < 0 <= now:
                when, qpos_e, qvel_e = self._joint_crossing(previous, (t, qpos, qvel, self.data.qacc.copy()), stance, g)
                return Event(JOINT, g.joint, when, step_index, self._section_of(qpos_e, qvel_e, stance),
                             guard_of=domain.name)
        return None

    def _joint_crossing(self, before, after, stance: str, guard) -> tuple[float, np.ndarray, np.ndarray]:
        """(t, qpos, qvel) where a joint guard's coordinate crosses its value between two control ticks,
        on the cubic Hermite interpolation of the state through both ticks' positions, velocities and
        accelerations."""
        t0, qpos0, qvel0, qacc0 = before[:4]
        t1, qpos1, qvel1, qacc1 = after
        dt = t1 - t0
        displacement = np.zeros(self.model.nv)
        mujoco.mj_differentiatePos(self.model, displacement, 1.0, qpos0, qpos1)

        def state(s: float) -> tuple[np.ndarray, np.ndarray]:
            h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
            qpos = qpos0.copy()
            mujoco.mj_integratePos(self.model, qpos, h01 * displacement + dt * (h10 * qvel0 + h11 * qvel1), 1.0)
            return qpos, h00 * qvel0 + h10 * dt * qacc0 + (1 - h00) * qvel1 + h11 * dt * qacc1

        def value(s: float) -> float:
            return guard.direction * (self.pin_state(*state(s), stance)[0][guard.q_index] - guard.value)

        s = brentq(value, 0.0, 1.0, xtol=1e-14)
        return (t0 + s * dt, *state(s))

    def _step2(self, landing_geom: int) -> tuple[float, np.ndarray, np.ndarray] | None:
        """`mj_step2`; if the landing geom ends the step deeper than ONSET_PENETRATION in the floor, the
        step is retaken shorter (regula falsi on its length) until the geom ends it ONSET_PENETRATION
        deep to within ONSET_TOLERANCE. Called after `mj_step1`.

        Returns:
            (t, qpos, qvel) at the contact onset when the step was shortened, else None.
        """
        m, d = self.model, self.data
        if not self.align_impacts:
            mujoco.mj_step2(m, d)
            return None
        start_error = self._geom_depth(d, landing_geom) - ONSET_PENETRATION  # kinematics of mj_step1
        if start_error >= 0:  # already in the floor: too late to align this landing
            mujoco.mj_step2(m, d)
            return None
        mujoco.mj_getState(m, d, self._saved_state, self._state_spec)
        mujoco.mj_step2(m, d)
        mujoco.mj_kinematics(m, d)
        error = self._geom_depth(d, landing_geom) - ONSET_PENETRATION
        if error <= 0:
            return None
        low, high = (0.0, start_error), (self.timestep, error)  # (step length, depth error) brackets
        for _ in range(ONSET_ATTEMPTS):
            tau = low[0] - low[1] * (high[0] - low[0]) / (high[1] - low[1])
            mujoco.mj_setState(m, d, self._saved_state, self._state_spec)
            mujoco.mj_step1(m, d)
            m.opt.timestep = tau
            mujoco.mj_step2(m, d)
            m.opt.timestep = self.timestep
            mujoco.mj_kinematics(m, d)
            error = self._geom_depth(d, landing_geom) - ONSET_PENETRATION
            if abs(error) < ONSET_TOLERANCE:
                break
            if error > 0:
                high = (tau, error)
            else:
                low = (tau, error)
        return d.time, d.qpos.copy(), d.qvel.copy()

    def _rigid_post_impact(self, q_minus: np.ndarray, v_minus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The relabeled state the hybrid model's footstrike gives a relabeled pre-impact state: its
        rigid impact (if the relabeling domain has one), then the mirror map."""
        impact = self.robot.relabeling_domain.impact
        v_plus = v_minus if impact is None else self._impact_dynamics.impact(q_minus, v_minus, impact)[0]
        return self.robot.mirror.q(q_minus), self.robot.mirror.v(v_plus)

    def _normal_speed(self, site_id: int) -> float:
        """|normal velocity| of a site, m/s (velocities of the last mj_step1)."""
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, site_id, self._velocity, 0)
        return abs(float(self._velocity[3:] @ self.ground.normal))

    def _extrapolate_to_onset(self, clear, geom: int) -> tuple[float, np.ndarray, np.ndarray]:
        """The onset (t, qpos, qvel) of a collision geom's contact, extrapolated to second order in time
        from the last state (t, qpos, qvel, qacc) at which it was clear of the ground."""
        t0, qpos0, qvel0, qacc0 = clear[:4]
        scratch = self._scratch

        def state(tau: float) -> tuple[np.ndarray, np.ndarray]:
            qpos = qpos0.copy()
            mujoco.mj_integratePos(self.model, qpos, qvel0 + 0.5 * qacc0 * tau, tau)
            return qpos, qvel0 + qacc0 * tau

        def guard(tau: float) -> float:
            scratch.qpos[:] = state(tau)[0]
            mujoco.mj_kinematics(self.model, scratch)
            return self._geom_depth(scratch, geom) - ONSET_PENETRATION

        taus, values = [0.0, 1e-4], [guard(0.0), guard(1e-4)]
        for _ in range(4):  # secant iterations on guard(tau) = 0
            if values[-1] == values[-2]:
                break
            taus.append(taus[-1] - values[-1] * (taus[-1] - taus[-2]) / (values[-1] - values[-2]))
            values.append(guard(taus[-1]))
        return (t0 + taus[-1], *state(taus[-1]))

    def _footstrike(self, onset, stance: str, index: int, step: StepAccumulator):
        """The record of the step ending at a footstrike, from the landing foot's contact onset
        (t, qpos, qvel): MuJoCo's Poincaré section (see module doc).

        Returns:
            (record, hip position at the strike, landing foot's normal speed at the strike).
        """
        strike_time, qpos, qvel = onset
        robot, normal = self.robot, self.ground.normal
        frames = (robot.legs[stance].frame_id, robot.legs[other_leg(stance)].frame_id)
        q, v = robot.q_from_mujoco(qpos), robot.v_from_mujoco(qpos, qvel)
        p_stance, p_swing = (self.dynamics.frame_position(q, f) for f in frames)
        hip_W = self.dynamics.frame_position(q, robot.hip_frame_id)
        pelvis_x = self.dynamics.frame_rotation(q, robot.hip_frame_id)[:, 0]
        landing_speed = abs(float(normal @ self.dynamics.frame_velocity(q, v, frames[1])))
        period = strike_time - step.start_time
        heights = np.array(step.swing_heights).reshape(-1, len(self._leg_points[other_leg(stance)]))
        record = StepRecord(
            index=index, stance=stance, time=strike_time,
            pre_impact=robot.section_coordinates(*self.pin_state(qpos, qvel, stance)),
            post_impact=step.post_impact, period=period,
            step_length=float(self.ground.forward @ (p_swing - p_stance)),
            step_width=float(abs(self.ground.lateral @ (p_swing - p_stance))),
            speed=float(self.ground.forward @ (hip_W - step.hip_W) / period) if period > 0 else 0.0,
            min_normal_force=step.min_normal_force, max_friction_ratio=step.max_friction_ratio,
            peak_torques=step.peak_torques, energy=self.dynamics.energy(q, v),
            double_support=step.double_support,
            swing_clearance=min((swing_clearance(heights[:, j]) for j in range(heights.shape[1])), default=math.nan),
            swing_scuffs=step.scuffs,
            heading=math.atan2(float(self.ground.lateral @ pelvis_x), float(self.ground.forward @ pelvis_x)),
        )
        return record, hip_W, landing_speed

    def _fall(self, t: float, step_start: float, check_warnings: bool) -> Fall | None:
        """Why the walk ends at t (a fall, a MuJoCo warning, an interruption), or None. MuJoCo warnings
        are checked when `check_warnings`."""
        warnings = self._warnings
        p_W_hip = self.data.site_xpos[self.ids.hip_site]
        if check_warnings and warnings.any():
            texts = [f"{name}: {mujoco.mju_warningText(i, int(self.data.warning[i].lastinfo))}"
                     for i, (name, n) in enumerate(zip(_WARNINGS, warnings)) if n]
            return Fall(f"MuJoCo warning {'; '.join(texts)}", t)
        hip_height = float(self.ground.height(p_W_hip))
        if not hip_height == hip_height:  # NaN
            return Fall("non-finite state", t)
        s, y = float(p_W_hip @ self.ground.forward), float(p_W_hip @ self.ground.lateral)
        if self._terrain is not None and not self._terrain.covers(s, y):
            return Fall(f"hip at {s:.3f} m along and {y:.3f} m across the ground, off the terrain (it covers "
                        f"{-BEHIND_M:g} to {self._terrain.end_m:g} m along, {FLAT_REACH_M:g} m either side, its "
                        f"rough patch {self._terrain.half_width_m:g} m)", t)
        if hip_height < self.stop.min_hip_height:
            return Fall(f"hip {hip_height:.3f} m above the ground, below the {self.stop.min_hip_height} m limit", t)
        if t - step_start > self.stop.max_step_duration:
            return Fall(f"no footstrike for {self.stop.max_step_duration} s", t)
        torso = self.ids.torso_site
        if torso is not None:
            cos_tilt = float(self.data.site_xmat[torso][2::3] @ self.ground.normal)  # z axis . n
            if cos_tilt < self._cos_max_tilt:
                tilt = math.acos(max(-1.0, min(1.0, cos_tilt)))
                return Fall(f"torso tilted {tilt:.3f} rad from the ground normal, beyond the "
                            f"{self.stop.max_torso_tilt} rad limit", t)
        interrupted = self._interrupted()
        if interrupted:
            return Fall(f"interrupted ({interrupted})", t)
        return None

    def _controller_fall(self, reason: str, t: float, step_start: float) -> Fall:
        """The fall a controller's failure at t ends the walk with: `_fall`'s when it finds one (a MuJoCo
        warning or a non-finite state makes any controller fail), else `reason`."""
        return self._fall(t, step_start, check_warnings=True) or Fall(reason, t)
