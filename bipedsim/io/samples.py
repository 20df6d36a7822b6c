"""What a run's sampled states imply and the loop does not keep: body poses, contact-point positions,
centre of mass, energies, normal forces and friction use. Recordings and report figures share it."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from bipedsim.engines.hybrid import HybridModel, HybridStep
from bipedsim.model.terrain import Ground

SAMPLE_RATE_HZ = 100.0
"""Samples per second of simulated time of a hybrid-model step (as a MuJoCo recording's frames)."""


@dataclass
class Kinematics:
    """Per sample (first axis): body poses (bodies 1..nbody-1), contact points' positions (world, in
    the order of the robot's contact points), the centre of mass, and energies in J (potential from
    the world origin)."""

    xpos: np.ndarray
    xquat: np.ndarray
    points: np.ndarray
    com: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray


def kinematics(m: mujoco.MjModel, point_sites: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> Kinematics:
    """The kinematics and energies of MuJoCo states (qpos, qvel) (one row per sample)."""
    d = mujoco.MjData(m)
    n = len(qpos)
    out = Kinematics(np.zeros((n, m.nbody - 1, 3)), np.zeros((n, m.nbody - 1, 4)), np.zeros((n, len(point_sites), 3)),
                     np.zeros((n, 3)), np.zeros(n), np.zeros(n))
    for i in range(n):
        d.qpos[:], d.qvel[:] = qpos[i], qvel[i]
        mujoco.mj_fwdPosition(m, d)  # kinematics, centre of mass, mass matrix
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        out.xpos[i], out.xquat[i] = d.xpos[1:], d.xquat[1:]
        out.points[i] = d.site_xpos[point_sites]
        out.com[i] = d.subtree_com[0]
        out.potential[i], out.kinetic[i] = d.energy
    return out


def normal_and_friction_use(forces: np.ndarray, ground: Ground) -> tuple[np.ndarray, np.ndarray]:
    """(normal force in N, friction use |f_t| / (mu f_n), 0 where f_n <= 0) from contact forces
    (..., 3) in world axes."""
    normal = forces @ ground.normal
    tangential = np.sqrt(np.maximum((forces * forces).sum(axis=-1) - normal * normal, 0.0))
    use = np.divide(tangential, ground.friction * normal, out=np.zeros_like(normal), where=normal > 0)
    return normal, use


def hybrid_step_samples(model: HybridModel, step: HybridStep, index: int = 0,
                        rate_hz: float = SAMPLE_RATE_HZ) -> dict[str, np.ndarray]:
    """The `index`-th step of a hybrid-model walk at `rate_hz` (`HybridModel.resample`), with the keys
    of a MuJoCo `Trajectory` (no contact forces: the rigid model's are its multipliers) and the
    relabeled Pinocchio state `q`, `v`; MuJoCo states of the relabeled robot (stance 'left')."""
    robot, controller = model.robot, model.controller
    t_step = step.phases[0].t_start
    rows: dict[str, list] = {k: [] for k in ("time", "q", "v", "qpos", "qvel", "ctrl", "domain", "stance", "output",
                                             "output_rate")}
    for name, times, states in model.resample(step, index, rate_hz):
        domain = robot.domains[name]
        for t, y in zip(times, states):
            q, v = y[:robot.nq], y[robot.nq:]
            outputs = controller.virtual_constraints(q, v) or (np.zeros(0), np.zeros(0))
            u = model.torques(domain, t, q, v, index, t_step)
            for key, value in zip(rows, (t, q, v, robot.qpos_from_pin(q), robot.qvel_from_pin(q, v), u, name, "left",
                                         *outputs)):
                rows[key].append(value)
    return {k: np.array(v) for k, v in rows.items()}
