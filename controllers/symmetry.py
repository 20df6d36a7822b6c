"""Controlled symmetries: potential shaping that "rotates the world" (Spong & Bullo 2005; tutorial sec. 6.3).

The feedback K_gamma(q) = G(q) - G(Psi_gamma(q)) replaces gravity's generalized force by that of
gravity rotated by gamma about the lateral axis (tilted toward the walking direction), so the robot
on a ground of slope beta moves as the passive robot on a slope of beta + gamma. The controller is
told the gait to mimic, `gait_slope_deg` (the virtual slope), and the ground's slope,
`ground_slope_deg` (a scenario passes its `scene.slope_deg`), and rotates by their difference,
gamma = gait slope - ground slope: on every ground its gait, measured from the ground normal, is the
passive gait of the virtual slope (its gait on flat ground is that gait rotated by the virtual slope).

K_gamma acts through the actuators; the active domain's contacts and joint locks absorb the
components along the directions they hold, so u solves B_a u + J' d_lambda = G(q) - G_gamma(q) with
B_a the actuators of the joints the domain leaves free, a square system: the shaping domains must be
fully actuated (checked when the controller is built). Joints listed in `damped_joints` (a light swing
foot's ankle, locked in the hybrid model) get a PD law instead.

On a robot with several domains (the kneed biped, tutorial sec. 6.3) the shaping acts only in the
fully actuated ones, `shaping_domains`; there the scuffing prevention pushes the swing toe up with
mu_1 exp(-mu_2 p_z) N, realised through the actuators like the shaping (the paper prints the exponent
without its minus sign: a repulsion that grows with height would not keep the toe off the ground).
The spring-dampers of `spring_joints`, -k Theta - c dTheta/dt on joints with motors of their own,
act in every domain on top of the rest (K^Theta, Theta_0 = 0).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from bipedsim.dynamics import Dynamics
from bipedsim.errors import ControllerError, InputError
from bipedsim.model.constraints import JointLock
from bipedsim.schema import Field, Schema
from controllers.base import DAMPED_JOINT_PARAMETERS, ControlInput, Controller, DampedJoints


_MAX_EXPONENT = 50.0
"""Largest exponent of the scuffing prevention's force (e^50 mu_1): beyond it the swing toe is deep in
the ground and the walk has failed."""

SLOPE_PARAMETERS: Schema = {
    "gait_slope_deg": Field(float, minimum=-30.0, maximum=30.0,
                            doc="slope of the passive gait the robot is made to walk (the virtual slope), "
                                "degrees, positive = downhill in +x"),
    "ground_slope_deg": Field(float, default=0.0, minimum=-30.0, maximum=30.0, inherit="scene.slope_deg",
                              doc="slope of the ground the robot walks on, degrees, positive = downhill in +x; "
                                  "in a scenario, its scene.slope_deg unless set here"),
}
"""Parameters of a controlled symmetry: the gait's slope and the ground's, rotated by their difference."""


def shaping_rotation_deg(params) -> float:
    """gamma = gait slope - ground slope, degrees: the rotation of gravity that makes a robot on the
    ground feel the gait's slope."""
    return params["gait_slope_deg"] - params["ground_slope_deg"]


def rotated_gravity(model: pin.Model, slope_deg: float) -> np.ndarray:
    """The gravity vector of `model` rotated by slope_deg about the lateral (y) axis, toward +x: what a
    robot standing on a slope of slope_deg (downhill in +x) feels in its ground frame."""
    gamma = math.radians(slope_deg)
    return np.linalg.norm(model.gravity.linear) * np.array([math.sin(gamma), 0.0, -math.cos(gamma)])


class SymmetryController(Controller):
    """u = B^+ (G(q) - G_gamma(q)), with the stance contact's reaction taking up the rest; see the module doc."""

    parameters = {
        **SLOPE_PARAMETERS,
        **DAMPED_JOINT_PARAMETERS,
        "shaping_domains": Field(list, item=str, default=[],
                                 doc="domains where the shaping and the scuffing prevention act (empty: all)"),
        "spring_joints": Field(list, item=str, default=[],
                               doc="joints with a spring-damper in every domain, on their own motors (relabeled frame)"),
        "spring_k": Field(float, default=0.0, minimum=0.0, doc="spring-damper stiffness k_Theta, N m/rad"),
        "spring_c": Field(float, default=0.0, minimum=0.0, doc="spring-damper damping c_Theta, N m s/rad"),
        "scuff_force_N": Field(float, default=0.0, minimum=0.0,
                               doc="scuffing prevention mu_1: the upward force on the swing toe at the ground, N (0: off)"),
        "scuff_decay_per_m": Field(float, default=100.0, minimum=0.0,
                                   doc="scuffing prevention mu_2: its decay with the toe's height, 1/m"),
        "scuff_point": Field(str, default="", doc="the swing leg's contact point it pushes (default: its first)"),
    }

    def __init__(self, robot, params):
        super().__init__(robot, params)
        self.gamma_deg = shaping_rotation_deg(self.params)
        self._rotated = pin.Model(robot.model)
        self._rotated.gravity.linear = rotated_gravity(robot.model, self.gamma_deg)
        self._data, self._rotated_data = robot.model.createData(), self._rotated.createData()
        self.dynamics = Dynamics(robot)
        self.damped = DampedJoints.from_params(robot, self.params)
        self.springs = DampedJoints(robot, self.params["spring_joints"], self.params["spring_k"],
                                    self.params["spring_c"], "controller.params.spring_joints")
        self._shaping = self._shaping_actuators(robot, self.params["shaping_domains"])
        point, points = self.params["scuff_point"], [c.name for c in robot.legs["right"].contacts]
        if point and point not in points:
            raise InputError(f"key 'controller.params.scuff_point': robot '{robot.name}' has no contact point "
                             f"'{point}' on its legs; its contact points: {', '.join(points)}")
        self._scuff_frame = robot.contact_point("right", point or None).frame_id
        slope = math.radians(self.params["ground_slope_deg"])
        self._ground_normal = np.array([math.sin(slope), 0.0, math.cos(slope)])

    def _shaping_actuators(self, robot, names: list[str]) -> dict[str, np.ndarray]:
        """Per shaping domain, the actuators that realise the shaping: neither damped nor driving a joint
        the domain locks. Each domain must then be fully actuated (checked at the neutral configuration)."""
        domains = robot.domains
        unknown = [n for n in names if n not in domains]
        if unknown:
            raise InputError(f"key 'controller.params.shaping_domains': robot '{robot.name}' has no domain "
                             f"{', '.join(map(repr, unknown))}; its domains: {', '.join(domains)}")
        actuators = {}
        for domain in (domains[n] for n in names) if names else domains.values():
            locked = [c.v_index for c in domain.constraints if isinstance(c, JointLock)]
            free = [a for a in self.damped.others if not np.any(robot.B[locked, a])]
            J = self.dynamics.constraint_jacobian(pin.neutral(robot.model), domain.constraints)
            A = np.hstack([robot.B[:, free], J.T])
            if A.shape[0] != A.shape[1] or np.linalg.matrix_rank(A) < A.shape[0]:
                raise InputError(f"key 'controller.type': controller 'symmetry': robot '{robot.name}' is not fully "
                                 f"actuated in domain '{domain.name}' ({len(free)} shaping actuators and "
                                 f"{J.shape[0]} held velocity components for {robot.nv} degrees of freedom)")
            actuators[domain.name] = np.array(free, dtype=int)
        return actuators

    def shaping_force(self, q: np.ndarray) -> np.ndarray:
        """G(q) - G_gamma(q): generalized gravity minus that of the rotated gravity, N or N m."""
        return (pin.computeGeneralizedGravity(self.robot.model, self._data, q)
                - pin.computeGeneralizedGravity(self._rotated, self._rotated_data, q))

    def scuff_force(self, q: np.ndarray, ground_frame: int) -> np.ndarray:
        """The scuffing prevention's generalized force: mu_1 exp(-mu_2 p_z) up the ground normal at the
        swing toe, p_z its height above the plane of the stance contact `ground_frame`."""
        model, data = self.robot.model, self._data
        pin.framesForwardKinematics(model, data, q)  # computeFrameJacobian places only the toe's own chain
        J = pin.computeFrameJacobian(model, data, q, self._scuff_frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        height = self._ground_normal @ (data.oMf[self._scuff_frame].translation - data.oMf[ground_frame].translation)
        exponent = -self.params["scuff_decay_per_m"] * height
        if exponent > _MAX_EXPONENT:
            raise ControllerError(f"scuffing prevention: the swing toe is {-height:.3g} m below the ground")
        force = self.params["scuff_force_N"] * math.exp(exponent)
        return force * (self._ground_normal @ J)

    def torques(self, x: ControlInput) -> np.ndarray:
        u = np.zeros(self.robot.nu)
        shaping = self._shaping.get(x.domain.name)
        if shaping is not None:
            target = self.shaping_force(x.q)
            if self.params["scuff_force_N"]:
                target += self.scuff_force(x.q, x.domain.contacts[0].frame_id)
            J = self.dynamics.constraint_jacobian(x.q, x.domain.constraints)
            try:
                solution = np.linalg.solve(np.hstack([self.robot.B[:, shaping], J.T]), target)
            except np.linalg.LinAlgError as exc:
                raise ControllerError("controlled symmetry: singular actuation") from exc
            u[shaping] = solution[: len(shaping)]
        u[self.damped.actuators] = self.damped.torques(x.q, x.v)
        u[self.springs.actuators] += self.springs.torques(x.q, x.v)
        return u
