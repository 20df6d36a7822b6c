"""What a MuJoCo run leaves behind: a record per step, its events, the sampled trajectory, the outcome."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

ONSET, LIFT_OFF, JOINT, PUSH = "onset", "lift_off", "joint", "push"
"""Event kinds: a contact point's contact begins or ends, a joint reaches a domain guard's value, a
push (`disturbances.Push`) begins."""


@dataclass(frozen=True)
class StopRules:
    """When a run ends early.

    Attributes:
        min_hip_height: hip height above the ground below which the walker has fallen, m.
        max_step_duration: a step longer than this is a stall, s.
        max_torso_tilt: angle between the torso's z axis and the ground normal beyond which the walker
            has fallen, rad (robots with a torso site only).
        max_torque: a controller torque (or force) beyond this on any actuator ends the run, N m (inf:
            none): a controller far outside its domain throws an unlimited robot about long before
            MuJoCo's integrator gives up.
    """

    min_hip_height: float = 0.5
    max_step_duration: float = 3.0
    max_torso_tilt: float = 1.0
    max_torque: float = math.inf


@dataclass(frozen=True)
class Event:
    """Something that happened in a MuJoCo run, with the state just before it.

    Attributes:
        kind: ONSET, LIFT_OFF or JOINT.
        what: the physical leg and contact point ('right foot'), or the joint (relabeled frame).
        time: s.
        step: index of the step it happened in (-1: a pre-impact start's first footstrike, which begins step 0).
        state: relabeled section coordinates just before the event: for the footstrike the aligned
            contact onset, for other onsets the onset extrapolated from the last contact-free control
            tick, for lift-offs the last control tick in contact, for joints the crossing interpolated
            between two control ticks (cubic Hermite in positions, velocities and accelerations).
        guard_of: the domain whose guard the event is (robot.toml), or None.
        scuff: a swing contact point touched the ground before its footstrike.
    """

    kind: str
    what: str
    time: float
    step: int
    state: np.ndarray
    guard_of: str | None = None
    scuff: bool = False


@dataclass
class StepRecord:
    """One step of a MuJoCo run: the single-support phase on `stance` and the footstrike that ends it.

    Attributes:
        index: step number, from 0.
        stance: physical stance leg during the step.
        time: footstrike time (the relabeling domain's guard), s.
        pre_impact: relabeled section coordinates just before the footstrike.
        post_impact: relabeled section coordinates once the impact that began the step had settled
            (former stance foot off the ground, landing foot at rest); NaN if it never settled.
        period: time since the previous footstrike (or the start), s.
        step_length: distance from stance to landing foot along the ground, m.
        step_width: lateral distance between the feet at the footstrike, m.
        speed: hip displacement along the ground divided by the period, m/s.
        min_normal_force: smallest stance-leg normal force in single support, N.
        max_friction_ratio: largest |f_tangential| / f_normal of the stance leg in single support.
        peak_torques: per actuator (MuJoCo's order: the physical motor, not the relabeled role), its
            largest |ctrl| during the step, N m.
        energy: mechanical energy just before the footstrike, J (potential from the world origin).
        double_support: time from the step's start until the former stance foot lifted off, s.
        swing_clearance: how close the swing leg's contact geoms came to the floor between lift-off and
            footstrike (`bipedsim.dynamics.admissibility.swing_clearance` of their distance to the
            floor at each control tick), m; negative: they passed through it (scuffing exemption).
        swing_scuffs: contacts of the swing leg with the floor before its footstrike.
        heading: the pelvis's heading at the footstrike, rad: the angle about the ground normal from the
            ground's forward axis to the hip frame's x axis (a walker whose stance foot holds yaw keeps it).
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
    peak_torques: np.ndarray
    energy: float
    double_support: float
    swing_clearance: float
    swing_scuffs: int
    heading: float


class Trajectory:
    """States sampled during a run, for recordings and figures: per sample the time, qpos, qvel, ctrl,
    each contact point's force from the floor (world axes), the active domain, the physical stance
    leg and the controller's virtual-constraint outputs (y, dy/dt; empty when it has none). Poses,
    centre of mass and energies follow from qpos and qvel (`bipedsim.io.samples`)."""

    def __init__(self, force_adr: list[int]):
        self._force_index = np.array([[adr + 1, adr + 2, adr + 3] for adr in force_adr])  # per point: f_x, f_y, f_z
        self.samples: dict[str, list] = {k: [] for k in ("time", "qpos", "qvel", "ctrl", "contact_force", "domain",
                                                          "stance", "output", "output_rate")}

    def add(self, t: float, qpos: np.ndarray, qvel: np.ndarray, d: mujoco.MjData, domain: str, stance: str,
            outputs: tuple[np.ndarray, np.ndarray] | None) -> None:
        """Append the state at t (the contact forces of `d` belong to t, see the loop's doc)."""
        s = self.samples
        s["time"].append(t)
        s["qpos"].append(qpos)
        s["qvel"].append(qvel)
        s["ctrl"].append(d.ctrl.copy())
        s["contact_force"].append(-d.sensordata[self._force_index])  # the sensors give the foot's force on the floor
        s["domain"].append(domain)
        s["stance"].append(stance)
        y, dy = outputs if outputs is not None else (np.zeros(0), np.zeros(0))
        s["output"].append(y)
        s["output_rate"].append(dy)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in self.samples.items()}


def domain_durations(start: float, events: list[Event]) -> dict[str, float]:
    """How long a step spent in each domain, s: from `start` (the step's beginning) each of its guard
    events in time order ends the domain it is the guard of (the footstrike the relabeling one's)."""
    durations: dict[str, float] = {}
    for e in sorted((e for e in events if e.guard_of), key=lambda e: e.time):
        durations[e.guard_of] = durations.get(e.guard_of, 0.0) + e.time - start
        start = e.time
    return durations


def domain_shares(durations: list[dict[str, float]]) -> dict[str, float]:
    """Each domain's mean share of the step time over steps' `domain_durations` (or a hybrid step's
    phases), as fractions that sum to 1."""
    totals: dict[str, float] = {}
    for step in durations:
        period = sum(step.values())
        for name, t in step.items():
            totals[name] = totals.get(name, 0.0) + t / period / len(durations)
    return totals


@dataclass
class RunResult:
    """The outcome of a MuJoCo run: its steps, every event, and how it ended (a fall: why, and the
    control tick at which the loop found it, s)."""

    steps: list[StepRecord]
    events: list[Event]
    fell: bool
    fall_reason: str | None
    fall_time: float | None
    sim_time: float
    wall_time: float
    trajectory: Trajectory | None


class StepAccumulator:
    """What the loop gathers during one step for its record."""

    def __init__(self, start_time: float, hip_W: np.ndarray, n_section: int, settle_speed: float):
        self.start_time, self.hip_W = start_time, hip_W
        self.post_impact = np.full(n_section, np.nan)
        self.settle_speed: float | None = settle_speed  # None once the post-impact state is taken
        self.double_support = np.nan
        self.min_normal_force, self.max_friction_ratio = np.inf, 0.0
        self.peak_torques = np.zeros(0)
        self.swing_heights: list[np.ndarray] = []  # per control tick after lift-off: each swing point's height
        self.scuffs = 0
