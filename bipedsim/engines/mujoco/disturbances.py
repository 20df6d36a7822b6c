"""Disturbances the MuJoCo loop applies to a walk: a push, a simulated body that differs from the
controller's model, lagging and limited actuators, noisy and delayed state measurements, and (through
the ground) rough ground and steps.

A push is a force pulse of constant magnitude on one body (through `mjData.xfrc_applied`, at the
body's centre of mass), given as an impulse in N s over a duration, or as a force in N over it. It
starts at a phase of one step: a fraction of the step before's period after the step's footstrike.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import mujoco
import numpy as np

from bipedsim.model.terrain import Terrain

TARGETS = ("hip", "torso")
"""Where a push may act: the body of the robot's hip site or of its torso site."""


@dataclass(frozen=True)
class Push:
    """A horizontal force pulse.

    Attributes:
        step: the step it acts in (from 1: its phase is measured against the step before's period).
        phase: when it starts, as a fraction of the step before's period after the step's footstrike.
        force_N: magnitude of the force, N.
        duration_s: how long it acts, s.
        direction_deg: its direction in the world's horizontal plane, from the walking direction +x
            toward +y (0: forward, 90: to the left, 180: backward).
        target: 'hip' or 'torso'.
    """

    step: int
    phase: float
    force_N: float
    duration_s: float
    direction_deg: float
    target: str

    @property
    def impulse_Ns(self) -> float:
        return self.force_N * self.duration_s

    @property
    def force(self) -> np.ndarray:
        """The force vector in world axes, N."""
        angle = math.radians(self.direction_deg)
        return self.force_N * np.array([math.cos(angle), math.sin(angle), 0.0])

    def window(self, step_start: float, previous_period: float) -> tuple[float, float]:
        """(start, end) times of the pulse in a step that began at step_start, s."""
        start = step_start + self.phase * previous_period
        return start, start + self.duration_s


@dataclass(frozen=True)
class Mismatch:
    """The simulated robot differs from its model file in one body, while the controller keeps the
    file's values (its Pinocchio model): the body's mass and rotational inertia scaled, its centre of
    mass moved.

    Attributes:
        target: 'hip' or 'torso': the body of that site.
        mass_scale: factor on the body's mass.
        inertia_scale: factor on its principal moments of inertia.
        com_offset_m: displacement of its centre of mass in the body's frame, m.
    """

    target: str
    mass_scale: float
    inertia_scale: float
    com_offset_m: tuple[float, float, float]

    def apply(self, model: mujoco.MjModel, body: int) -> None:
        """Change the body in the compiled model, then recompute the model's derived constants
        (subtree masses, the constraint solver's inverse weights) at qpos0."""
        model.body_mass[body] *= self.mass_scale
        model.body_inertia[body] *= self.inertia_scale
        model.body_ipos[body] += self.com_offset_m
        mujoco.mj_setConst(model, mujoco.MjData(model))


@dataclass(frozen=True)
class Actuation:
    """What the motors do with the controller's torques.

    Attributes:
        lag_s: time constant of a first-order lag between the commanded and the applied torque, s
            (0: none); MuJoCo integrates it exactly as the actuators' activation (`mjDYN_FILTEREXACT`).
        torque_limit: largest |torque| (or force) any actuator applies, N m (0: the model's own ranges);
            the commanded value is clamped to it (MuJoCo's control range), the model's tighter ranges kept.
    """

    lag_s: float
    torque_limit: float

    def apply(self, spec: mujoco.MjSpec) -> None:
        """Set the actuators of a scene spec before it is compiled (a lag adds activation states)."""
        for actuator in spec.actuators:
            if self.lag_s:
                actuator.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
                actuator.dynprm = [self.lag_s] + [0.0] * (len(actuator.dynprm) - 1)
            if self.torque_limit:
                low, high = actuator.ctrlrange
                limited = actuator.ctrllimited == mujoco.mjtLimited.mjLIMITED_TRUE or \
                    (actuator.ctrllimited == mujoco.mjtLimited.mjLIMITED_AUTO and low < high)  # autolimits
                if not limited:
                    low, high = -math.inf, math.inf
                actuator.ctrlrange = [max(low, -self.torque_limit), min(high, self.torque_limit)]
                actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


@dataclass(frozen=True)
class Sensing:
    """What the controller sees of the state: Gaussian noise (seeded) and a delay.

    Noise is drawn per control tick and per degree of freedom in MuJoCo's tangent space (a rotation's
    noise turns its quaternion), with a standard deviation by kind of coordinate: angles and angular
    rates (hinges, the free joint's rotation), positions and linear velocities (slides, the free
    joint's translation). The delay is a whole number of control ticks: the controller at tick k gets
    the (noisy) state measured at tick k - delay_ticks, relabeled for the present stance leg; until
    that many ticks have passed, the state of the run's first tick.

    Attributes:
        angle_rad, rate_radps, position_m, velocity_mps: standard deviations.
        delay_ticks: control ticks of delay.
        seed: seed of the noise, the same sequence on every run of the simulation.
    """

    angle_rad: float
    rate_radps: float
    position_m: float
    velocity_mps: float
    delay_ticks: int
    seed: int

    def observer(self, model: mujoco.MjModel) -> "Observer":
        return Observer(self, model)


class Observer:
    """The state a controller sees (`Sensing`), tick after tick of one run."""

    def __init__(self, sensing: Sensing, model: mujoco.MjModel):
        self.sensing, self.model = sensing, model
        linear = np.zeros(model.nv, dtype=bool)
        for j in range(model.njnt):
            adr = model.jnt_dofadr[j]
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                linear[adr:adr + 3] = True
            elif model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                linear[adr] = True
        self._q_std = np.where(linear, sensing.position_m, sensing.angle_rad)
        self._v_std = np.where(linear, sensing.velocity_mps, sensing.rate_radps)
        self._noisy = bool(self._q_std.any() or self._v_std.any())
        self.reset()

    def reset(self) -> None:
        """Start the noise sequence and the delay line afresh (each run)."""
        self._rng = np.random.default_rng(self.sensing.seed)
        self._line: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=self.sensing.delay_ticks + 1)

    def observe(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The (qpos, qvel) the controller sees at this tick, given the true ones (new arrays)."""
        if self._noisy:
            qpos = qpos.copy()
            mujoco.mj_integratePos(self.model, qpos, self._rng.standard_normal(self.model.nv) * self._q_std, 1.0)
            qvel = qvel + self._rng.standard_normal(self.model.nv) * self._v_std
        self._line.append((qpos, qvel))
        return self._line[0]


@dataclass(frozen=True)
class Disturbances:
    """Everything a disturbed run changes from the scenario's nominal walk (each None: not changed).
    The terrain acts through the `Ground` the engines get (`Ground.terrain`)."""

    push: Push | None = None
    mismatch: Mismatch | None = None
    actuation: Actuation | None = None
    sensing: Sensing | None = None
    terrain: Terrain | None = None
