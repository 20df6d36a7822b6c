"""The MuJoCo walking loop: real (soft) contact, the controller at its own rate, a record per step.

One control tick at time t, every `control_period / timestep` MuJoCo steps:

  1. `mj_step1` computes kinematics, collisions and position/velocity sensors at t;
  2. the controller gets the relabeled Pinocchio state at t and sets `ctrl` (held until the next tick);
  3. `mj_step2` computes the contact forces at t (acceleration-stage sensors) and integrates;
  4. events are evaluated on the state at t: positions from step 1, contact forces from step 3, so
     nothing mixes the state before and after a step;
  5. the remaining MuJoCo steps of the control period run in C (`mj_step(..., nstep)`), or one by one
     while the armed swing foot is close to the ground (see impact alignment).

Footstrike: the armed swing foot's contact sensor reports contact. MuJoCo's Poincaré section is the
contact onset: the landing foot's collision geom `ONSET_PENETRATION` into the floor, the moment
before any contact force acts on it. (The hybrid model's section, swing-foot height above the stance
foot = 0, comes a fraction of a millisecond later: MuJoCo's stance foot sinks into the soft floor.)

Impact alignment: a time-stepping simulator starts a contact at the first step that finds the foot
below the ground, with a penetration anywhere between 0 and (impact speed x timestep). That jitter
makes the step-to-step map rough, and the walker never settles on its limit cycle to better than
the jitter. So, like any event-locating integrator, the loop retakes the one MuJoCo step in which
the landing foot enters the floor, shorter (regula falsi on its length), until it ends with the foot
`ONSET_PENETRATION` deep: that state is the footstrike's pre-impact state. Every impact then starts
from the same contact condition and the return map is smooth in the state. The physics (MuJoCo's soft
contact) is unchanged. With alignment off, the onset is extrapolated from the last contact-free
state instead.

Foot scuffing: a straight-legged walker's swing foot passes below the ground near mid-stance. As the
papers assume, its contact is disabled from the moment the former stance foot leaves the ground
until the swing foot has passed the stance foot and is above the ground; then it is armed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import mujoco
import numpy as np

from bipedsim.dynamics import Dynamics
from bipedsim.errors import InputError
from bipedsim.hybrid import Fall, build_domains, constrained_state, relabeling_domain
from bipedsim.robot import LEGS, Robot
from bipedsim.terrain import FLOOR_GEOM, Ground
from controllers.base import ControlInput, Controller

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

_OTHER = {"left": "right", "right": "left"}
_WARNINGS = [w.name for w in mujoco.mjtWarning.__members__.values() if w.name != "mjNWARNING"]


@dataclass(frozen=True)
class StopRules:
    """When a run ends early.

    Attributes:
        min_hip_height: hip height above the ground below which the walker has fallen, m.
        max_step_duration: a step longer than this is a stall, s.
        max_torso_tilt: angle between the torso's z axis and the ground normal beyond which the walker
            has fallen, rad (robots with a torso site only).
    """

    min_hip_height: float = 0.5
    max_step_duration: float = 3.0
    max_torso_tilt: float = 1.0


@dataclass
class StepRecord:
    """One step of a MuJoCo run: the single-support phase on `stance` and the footstrike that ends it.

    Attributes:
        index: step number, from 0.
        stance: physical stance leg during the step.
        time: footstrike time (on the Poincaré section), s.
        pre_impact: relabeled section coordinates just before the footstrike.
        post_impact: relabeled section coordinates once the impact that began the step had settled
            (former stance foot off the ground, landing foot at rest); NaN if it never settled.
        period: time since the previous footstrike (or the start), s.
        step_length: distance from stance to landing foot along the ground, m.
        step_width: lateral distance between the feet at the footstrike, m.
        speed: hip displacement along the ground divided by the period, m/s.
        min_normal_force: smallest stance-foot normal force in single support, N.
        max_friction_ratio: largest |f_tangential| / f_normal of the stance foot in single support.
        peak_torque: largest |u| of any actuator during the step, N m.
        energy: mechanical energy just before the footstrike, J (potential from the world origin).
        double_support: time from the step's start until the former stance foot lifted off, s.
    """

    index: int
    stance: str
    time: float
    pre_impact: np.ndarray
    post_impact: np.ndarray
    period: float
    step_length: float
    step_width: float
    speed: float
    min_normal_force: float
    max_friction_ratio: float
    peak_torque: float
    energy: float
    double_support: float


class Trajectory:
    """States sampled during a run for recording: time, qpos, ctrl, body poses, foot normal forces."""

    def __init__(self, force_adr: list[int], normal: np.ndarray):
        self._force_index = np.array([[adr + 1, adr + 2, adr + 3] for adr in force_adr])  # per leg: f_x, f_y, f_z
        self._normal = normal
        self.samples: dict[str, list] = {k: [] for k in ("time", "qpos", "ctrl", "xpos", "xquat", "normal_force")}

    def add(self, t: float, qpos: np.ndarray, d: mujoco.MjData) -> None:
        """Append the state at t (positions and contact forces of `d` belong to t, see module doc)."""
        s = self.samples
        s["time"].append(t)
        s["qpos"].append(qpos)
        s["ctrl"].append(d.ctrl.copy())
        s["xpos"].append(d.xpos[1:].copy())
        s["xquat"].append(d.xquat[1:].copy())
        s["normal_force"].append(-(d.sensordata[self._force_index] @ self._normal))  # the floor pushes up

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in self.samples.items()}


@dataclass
class RunResult:
    """The outcome of a MuJoCo run."""

    steps: list[StepRecord]
    fell: bool
    fall_reason: str | None
    sim_time: float
    wall_time: float
    trajectory: Trajectory | None


class Simulation:
    """The MuJoCo loop for one robot, ground and controller.

    Args:
        robot: the robot; its scene MJCF is compiled with the ground applied.
        ground: slope and friction.
        controller: gets relabeled Pinocchio states, returns actuator torques.
        control_period: controller period, s; a whole multiple of the timestep.
        timestep: MuJoCo timestep, s; None keeps the model's.
        stop: fall and stall rules.
        align_impacts: shorten the MuJoCo step in which a foot lands (see module doc).
    """

    def __init__(self, robot: Robot, ground: Ground, controller: Controller, control_period: float,
                 timestep: float | None = None, stop: StopRules = StopRules(), align_impacts: bool = True):
        self.robot, self.ground, self.controller, self.stop = robot, ground, controller, stop
        self.align_impacts = align_impacts
        spec = mujoco.MjSpec.from_file(str(robot.scene_path))
        ground.apply_to(spec, str(robot.scene_path))
        if timestep:
            spec.option.timestep = timestep
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        if self.model.nq != robot.mj_model.nq or self.model.nv != robot.nv:
            raise InputError(f"{robot.scene_path}: the scene adds degrees of freedom to the robot")
        self.timestep = float(self.model.opt.timestep)
        ratio = control_period / self.timestep
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise InputError(f"control period {control_period:g} s is not a whole multiple of the "
                             f"MuJoCo timestep {self.timestep:g} s")
        self.substeps = int(round(ratio))
        self.dynamics = Dynamics(robot)
        self._section_constraints = relabeling_domain(build_domains(robot)).constraints
        self.ids = robot.mujoco_indices(self.model)
        self._floor = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
        self._contact_flags = {
            leg: (int(self.model.geom_contype[geom]), int(self.model.geom_conaffinity[geom]))
            for leg, geom in self.ids.foot_geom.items()
        }
        self._fromto = np.zeros(6)
        self._scratch = mujoco.MjData(self.model)  # kinematics of extrapolated states
        self._state_spec = int(mujoco.mjtState.mjSTATE_INTEGRATION)
        self._saved_state = np.zeros(mujoco.mj_stateSize(self.model, self._state_spec))
        self._root_dofs = robot.root_translation_dofs
        self._velocity = np.zeros(6)
        self._normal = tuple(ground.normal.tolist())
        self._warnings = self.data.warning.number  # a live view of MuJoCo's warning counters
        self._cos_max_tilt = math.cos(stop.max_torso_tilt)

    # ------------------------------------------------------------------------- state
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
        touching = landing or stance
        self.robot.translate_root(d.qpos, (self._foot_depth(d, touching) - ONSET_PENETRATION) * self.ground.normal)
        mujoco.mj_kinematics(m, d)
        self._foot_depth(d, stance)  # leaves the stance foot's closest point in self._fromto[3:]
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jac(m, d, jacp, None, self._fromto[3:].copy(), m.geom_bodyid[self.ids.foot_geom[stance]])
        root = self._root_dofs
        d.qvel[root] -= np.linalg.lstsq(jacp[:, root], jacp @ d.qvel, rcond=None)[0]

    def _foot_depth(self, d: mujoco.MjData, leg: str) -> float:
        """How deep the foot's collision geom is in the floor, m (negative: above it), for the
        kinematics in `d`; its closest point to the floor is left in self._fromto[3:]."""
        return -mujoco.mj_geomDistance(self.model, d, self._floor, self.ids.foot_geom[leg], 1.0, self._fromto)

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

    def _enable_contact(self, leg: str, enabled: bool) -> None:
        geom = self.ids.foot_geom[leg]
        contype, conaffinity = self._contact_flags[leg] if enabled else (0, 0)
        self.model.geom_contype[geom], self.model.geom_conaffinity[geom] = contype, conaffinity

    # -------------------------------------------------------------------------- runs
    def run(self, q0: np.ndarray, v0: np.ndarray, steps: int, *, pre_impact: bool = False,
            record_every: int = 0, progress: Callable[[int], None] | None = None) -> RunResult:
        """Walk `steps` steps from the relabeled state (q0, v0) with the left leg in stance.

        Args:
            q0, v0: initial state; just after an impact (both feet on the ground, the right one about
                to lift off), or, with `pre_impact`, just before the right foot strikes: that first
                impact starts the first step and is not itself a step.
            record_every: keep every n-th control tick in the trajectory (0: keep none).
            progress: called with the number of completed steps after each footstrike.
        """
        self.set_state(q0, v0, "left", "right" if pre_impact else None)
        self.controller.reset()
        wall = time.perf_counter()
        try:
            records, fall = self._walk(steps, pre_impact, record_every, progress)
        finally:
            for leg in LEGS:
                self._enable_contact(leg, True)
            self.model.opt.timestep = self.timestep
        return RunResult(
            steps=records, fell=fall is not None, fall_reason=None if fall is None else str(fall),
            sim_time=float(self.data.time), wall_time=time.perf_counter() - wall,
            trajectory=self._trajectory if record_every else None,
        )

    def return_map(self, x_minus: np.ndarray) -> np.ndarray:
        """Poincaré map on the pre-impact section, on MuJoCo: section coordinates just before a
        footstrike to those just before the next (one step of this loop).

        Raises:
            Fall: the walker fell or stalled during the step.
        """
        result = self.run(*self.section_state(x_minus), 1, pre_impact=True)
        if result.fell:
            raise Fall(result.fall_reason, result.sim_time)
        return result.steps[0].pre_impact

    def section_state(self, x_minus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The relabeled pre-impact state of section coordinates x_minus (`hybrid.constrained_state`)."""
        return constrained_state(self.robot, self.dynamics, self._section_constraints, x_minus)

    def _walk(self, n_steps: int, pre_impact: bool, record_every: int, progress):
        """The loop. Returns (step records, None), or (the records so far, the Fall that ended it)."""
        m, d, robot, controller = self.model, self.data, self.robot, self.controller
        sensordata, site_xpos, ctrl = d.sensordata, d.site_xpos, d.ctrl
        normal, forward = self.ground.normal, self.ground.forward
        nx, ny, nz = self._normal
        sensor, site = self.ids.contact_sensor_adr, self.ids.foot_site
        hip_site, substeps_after_tick = self.ids.hip_site, self.substeps - 1
        mirror_u = robot.mirror.u
        self._trajectory = Trajectory([sensor[leg] for leg in LEGS], normal)
        for leg in LEGS:
            self._enable_contact(leg, True)

        # Leg roles: the stance leg carries the robot; the other is 'lifting' (the former stance foot,
        # contact on until it leaves the ground), 'swing' (contact off) or 'armed' (contact on).
        # A post-impact start has the right foot lifting off; a pre-impact start has it armed and
        # about to strike: that impact begins step 0 and makes no record.
        stance, role = "left", ("armed" if pre_impact else "lifting")
        records: list[StepRecord] = []
        initial_strike = pre_impact
        mujoco.mj_forward(m, d)
        # The post-impact state of the first step is the initial state (post-impact start) or is
        # taken when the initial impact has settled.
        step = _StepAccumulator(0.0, site_xpos[hip_site].copy(), len(robot.section_names), np.inf)
        # The landing foot's contact onset (t, qpos, qvel), from an aligned step; and, should there be
        # none, (t, qpos, qvel, qacc): the last state at which the armed swing foot was clear of the ground.
        onset = (0.0, d.qpos.copy(), d.qvel.copy()) if pre_impact else None
        clear = None
        tick = 0
        peak_u = np.zeros(robot.nu)  # running max of |u| over the step
        last_swing_height = math.inf
        stop = self.stop
        torso = self.ids.torso_site
        while True:
            mujoco.mj_step1(m, d)
            t = d.time
            swing = _OTHER[stance]
            qpos, qvel = d.qpos.copy(), d.qvel.copy()
            q, v = self.pin_state(qpos, qvel, stance)
            u = controller.torques(ControlInput(t, q, v, stance, len(records), t - step.start_time))
            ctrl[:] = mirror_u(u) if stance == "right" else u
            # Landing soon: armed, low (above the floor itself: the stance foot sinks into the soft
            # floor) and coming down. Then every MuJoCo step is checked for alignment. Not a pre-impact
            # start's first landing: `set_state` put it at its onset, and aligning it again would let
            # rounding (a hair above or below the onset) choose between two different first steps.
            near_ground = False
            if role == "armed" and not initial_strike:
                swing_height = site_xpos[site[swing]] @ normal
                near_ground = swing_height < NEAR_GROUND and swing_height < last_swing_height
                last_swing_height = swing_height
            # Contact forces at t (sensordata), then integration to t + dt, or to the landing.
            if near_ground:
                landing = self._step2(swing)
                if landing is not None:
                    onset = landing
            else:
                mujoco.mj_step2(m, d)

            swing_in_contact = sensordata[sensor[swing]] > 0
            if role == "armed":
                if swing_in_contact and (onset or clear) is not None:
                    step.peak_torque = float(peak_u.max(initial=0.0))
                    onset = onset or self._extrapolate_to_onset(clear, swing)
                    record, hip_W, landing_speed = self._footstrike(onset, stance, len(records), step)
                    controller.on_impact(ControlInput(onset[0], *self.pin_state(onset[1].copy(), onset[2].copy(), stance),
                                                      stance, len(records), onset[0] - step.start_time))
                    if not initial_strike:
                        records.append(record)
                        if progress:
                            progress(len(records))
                        if len(records) >= n_steps:
                            return records, self._fall(t, step.start_time, check_warnings=True)
                    initial_strike, near_ground = False, False
                    stance, role, last_swing_height = swing, "lifting", math.inf
                    step = _StepAccumulator(record.time, hip_W, len(robot.section_names), landing_speed * SETTLED)
                    peak_u[:] = 0.0
                    clear = onset = None
                elif near_ground and onset is None:
                    clear = (t, qpos, qvel, d.qacc.copy())
            elif role == "lifting" and not swing_in_contact:  # the former stance foot has left the ground
                role = "swing"
                self._enable_contact(swing, False)
                step.double_support = t - step.start_time
            if role != "lifting":  # single support
                adr = sensor[stance]
                # The sensor gives the force the foot exerts on the floor (world axes); the floor's on
                # the foot is its opposite. Scalars: this runs every control tick.
                fx, fy, fz = -sensordata[adr + 1], -sensordata[adr + 2], -sensordata[adr + 3]
                f_normal = fx * nx + fy * ny + fz * nz
                if f_normal < step.min_normal_force:
                    step.min_normal_force = f_normal
                if f_normal > 0:
                    ratio = math.sqrt(max(fx * fx + fy * fy + fz * fz - f_normal * f_normal, 0.0)) / f_normal
                    if ratio > step.max_friction_ratio:
                        step.max_friction_ratio = ratio
                if step.settle_speed is not None and self._normal_speed(site[stance]) < step.settle_speed:
                    # The impact has settled: this is MuJoCo's post-impact state.
                    step.post_impact, step.settle_speed = robot.section_coordinates(q, v), None
                    controller.on_footstrike(ControlInput(t, q, v, stance, len(records), t - step.start_time))
                if role == "swing" and (site_xpos[site[swing]] - site_xpos[site[stance]]) @ forward > 0 \
                        and self._foot_depth(d, swing) < 0:
                    role = "armed"
                    self._enable_contact(swing, True)
            np.maximum(peak_u, np.abs(u), out=peak_u)

            # Falls: cheap tests every tick; `_fall` says which and why.
            if site_xpos[hip_site] @ normal < stop.min_hip_height or t - step.start_time > stop.max_step_duration \
                    or (torso is not None and d.site_xmat[torso][2::3] @ normal < self._cos_max_tilt) \
                    or (tick % WARNING_CHECK == 0 and self._warnings.any()) or not t == t:
                return records, self._fall(t, step.start_time, check_warnings=True)
            if record_every and tick % record_every == 0:
                self._trajectory.add(t, qpos, d)
            tick += 1
            if not substeps_after_tick:
                continue
            if near_ground and self.align_impacts:
                for _ in range(substeps_after_tick):
                    mujoco.mj_step1(m, d)
                    landing = self._step2(swing)
                    if landing is not None:
                        onset = landing
            else:
                mujoco.mj_step(m, d, nstep=substeps_after_tick)

    def _step2(self, landing_leg: str | None) -> tuple[float, np.ndarray, np.ndarray] | None:
        """`mj_step2`; if the foot of `landing_leg` ends the step deeper than ONSET_PENETRATION in the
        floor, the step is retaken shorter (regula falsi on its length) until the foot ends it
        ONSET_PENETRATION deep to within ONSET_TOLERANCE. Called after `mj_step1`.

        Returns:
            (t, qpos, qvel) at the contact onset when the step was shortened, else None.
        """
        m, d = self.model, self.data
        if landing_leg is None or not self.align_impacts:
            mujoco.mj_step2(m, d)
            return None
        start_error = self._foot_depth(d, landing_leg) - ONSET_PENETRATION  # kinematics of mj_step1
        if start_error >= 0:  # already in the floor: too late to align this landing
            mujoco.mj_step2(m, d)
            return None
        mujoco.mj_getState(m, d, self._saved_state, self._state_spec)
        mujoco.mj_step2(m, d)
        mujoco.mj_kinematics(m, d)
        error = self._foot_depth(d, landing_leg) - ONSET_PENETRATION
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
            error = self._foot_depth(d, landing_leg) - ONSET_PENETRATION
            if abs(error) < ONSET_TOLERANCE:
                break
            if error > 0:
                high = (tau, error)
            else:
                low = (tau, error)
        return d.time, d.qpos.copy(), d.qvel.copy()

    def _normal_speed(self, site_id: int) -> float:
        """|normal velocity| of a site, m/s (velocities of the last mj_step1)."""
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, site_id, self._velocity, 0)
        return abs(float(self._velocity[3:] @ self.ground.normal))

    def _extrapolate_to_onset(self, clear, leg: str) -> tuple[float, np.ndarray, np.ndarray]:
        """Without an aligned step: the onset (t, qpos, qvel) of the foot of `leg`, extrapolated to
        second order in time from the last state at which it was clear of the ground."""
        t0, qpos0, qvel0, qacc0 = clear
        scratch = self._scratch

        def state(tau: float) -> tuple[np.ndarray, np.ndarray]:
            qpos = qpos0.copy()
            mujoco.mj_integratePos(self.model, qpos, qvel0 + 0.5 * qacc0 * tau, tau)
            return qpos, qvel0 + qacc0 * tau

        def guard(tau: float) -> float:
            scratch.qpos[:] = state(tau)[0]
            mujoco.mj_kinematics(self.model, scratch)
            return self._foot_depth(scratch, leg) - ONSET_PENETRATION

        taus, values = [0.0, 1e-4], [guard(0.0), guard(1e-4)]
        for _ in range(4):  # secant iterations on guard(tau) = 0
            if values[-1] == values[-2]:
                break
            taus.append(taus[-1] - values[-1] * (taus[-1] - taus[-2]) / (values[-1] - values[-2]))
            values.append(guard(taus[-1]))
        return (t0 + taus[-1], *state(taus[-1]))

    def _footstrike(self, onset, stance: str, index: int, step: "_StepAccumulator"):
        """The record of the step ending at a footstrike, from the landing foot's contact onset
        (t, qpos, qvel): MuJoCo's Poincaré section (see module doc).

        Returns:
            (record, hip position at the strike, landing foot's normal speed at the strike).
        """
        strike_time, qpos, qvel = onset
        robot, normal = self.robot, self.ground.normal
        frames = (robot.legs[stance].frame_id, robot.legs[_OTHER[stance]].frame_id)
        q, v = robot.q_from_mujoco(qpos), robot.v_from_mujoco(qpos, qvel)
        p_stance, p_swing = (self.dynamics.frame_position(q, f) for f in frames)
        hip_W = self.dynamics.frame_position(q, robot.hip_frame_id)
        landing_speed = abs(float(normal @ self.dynamics.frame_velocity(q, v, frames[1])))
        period = strike_time - step.start_time
        record = StepRecord(
            index=index, stance=stance, time=strike_time,
            pre_impact=robot.section_coordinates(*self.pin_state(qpos, qvel, stance)),
            post_impact=step.post_impact, period=period,
            step_length=float(self.ground.forward @ (p_swing - p_stance)),
            step_width=float(abs(self.ground.lateral @ (p_swing - p_stance))),
            speed=float(self.ground.forward @ (hip_W - step.hip_W) / period) if period > 0 else 0.0,
            min_normal_force=step.min_normal_force, max_friction_ratio=step.max_friction_ratio,
            peak_torque=step.peak_torque, energy=self.dynamics.energy(q, v),
            double_support=step.double_support,
        )
        return record, hip_W, landing_speed

    def _fall(self, t: float, step_start: float, check_warnings: bool) -> Fall | None:
        """Why the walker has fallen at t, or None. MuJoCo warnings are checked when `check_warnings`."""
        warnings = self._warnings
        p_W_hip = self.data.site_xpos[self.ids.hip_site]
        if check_warnings and warnings.any():
            names = [name for name, n in zip(_WARNINGS, warnings) if n]
            return Fall(f"MuJoCo warning {', '.join(names)} (the simulation became unstable)", t)
        hip_height = float(p_W_hip @ self.ground.normal)
        if not hip_height == hip_height:  # NaN
            return Fall("non-finite state", t)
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
        return None


class _StepAccumulator:
    """What the loop gathers during one step for its record."""

    def __init__(self, start_time: float, hip_W: np.ndarray, n_section: int, settle_speed: float):
        self.start_time, self.hip_W = start_time, hip_W
        self.post_impact = np.full(n_section, np.nan)
        self.settle_speed: float | None = settle_speed  # None once the post-impact state is taken
        self.double_support = np.nan
        self.min_normal_force, self.max_friction_ratio, self.peak_torque = np.inf, 0.0, 0.0

