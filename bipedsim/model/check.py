"""MuJoCo against Pinocchio on one robot: the measured discrepancy between the two engines' dynamics.

At random states (joint angles in [-1, 1] rad, a random base pose, normal velocities) both engines
compute the mass matrix, the bias forces, gravity, the centre of mass and every contact point's
position and Jacobian; each difference is relative to the largest entry of the quantity (MuJoCo's
quantities are mapped into Pinocchio coordinates with T(q), `Robot.velocity_map`). One source feeds
both engines, so these agree to rounding: `tests/test_robot.py` requires 1e-9.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from bipedsim.model.robot import Robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def random_state(robot: Robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random Pinocchio state: joint angles in [-1, 1] rad, a random root pose, random velocities."""
    q = pin.neutral(robot.model)
    q[robot.vector_q] = rng.uniform(-1.0, 1.0, len(robot.vector_q))
    for _, _, iq, _ in robot.free_joints:
        q[iq:iq + 3] = rng.uniform(-1.0, 1.0, 3)
        q[iq + 3:iq + 7] = pin.Quaternion(*rng.normal(size=4)).normalized().coeffs()
    for iq, _ in robot.ball_joints:
        q[iq:iq + 4] = pin.Quaternion(*rng.normal(size=4)).normalized().coeffs()
    return q, rng.normal(size=robot.nv)


def velocity_map_rate(robot: Robot, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """dT/dt v for qvel = T(q) v: on a free joint, d/dt (R v_B) - R dv_B/dt = R (omega_B x v_B)."""
    rate = np.zeros(robot.nv)
    for _, da, iq, iv in robot.free_joints:
        R = pin.Quaternion(q[iq + 3:iq + 7]).toRotationMatrix()
        rate[da:da + 3] = R @ np.cross(v[iv + 3:iv + 6], v[iv:iv + 3])
    return rate


def _relative(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.abs(actual - expected).max() / max(np.abs(expected).max(), 1e-12))


def engine_discrepancy(robot: Robot, states: int = 50, seed: int = 7) -> dict[str, float]:
    """The largest relative difference between the engines over `states` random states, by quantity."""
    m, d = robot.mj_model, mujoco.MjData(robot.mj_model)
    data = robot.model.createData()
    indices = robot.mujoco_indices(m)
    rng = np.random.default_rng(seed)
    M_mj = np.zeros((robot.nv, robot.nv))
    worst: dict[str, float] = {}

    def keep(what: str, actual: np.ndarray, expected: np.ndarray) -> None:
        worst[what] = max(worst.get(what, 0.0), _relative(actual, expected))

    for _ in range(states):
        q, v = random_state(robot, rng)
        T = robot.velocity_map(q)
        d.qpos[:], d.qvel[:] = robot.qpos_from_pin(q), robot.qvel_from_pin(q, v)
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M_mj)
        M = pin.crba(robot.model, data, q)
        keep("mass matrix", np.triu(M) + np.triu(M, 1).T, T.T @ M_mj @ T)
        # Bias forces: qfrc_bias in MuJoCo dofs becomes T' (c + M_mj dT/dt v) in Pinocchio's.
        keep("bias forces", pin.nonLinearEffects(robot.model, data, q, v),
             T.T @ (d.qfrc_bias + M_mj @ velocity_map_rate(robot, q, v)))
        pin.centerOfMass(robot.model, data, q)
        keep("centre of mass", data.com[0], d.subtree_com[0])
        pin.computeJointJacobians(robot.model, data, q)
        pin.updateFramePlacements(robot.model, data)
        jacp, jacr = np.zeros((3, robot.nv)), np.zeros((3, robot.nv))
        for point, site in zip(indices.contact_points, indices.site):
            keep("contact point positions", data.oMf[point.frame_id].translation, d.site_xpos[site])
            mujoco.mj_jacSite(m, d, jacp, jacr, site)
            keep("contact point Jacobians", pin.getFrameJacobian(robot.model, data, point.frame_id, _LWA),
                 np.vstack([jacp, jacr]) @ T)
        d.qvel[:] = 0  # gravity alone
        mujoco.mj_forward(m, d)
        keep("gravity", pin.computeGeneralizedGravity(robot.model, data, q), T.T @ d.qfrc_bias)
    return worst
