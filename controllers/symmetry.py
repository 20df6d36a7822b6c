"""Controlled symmetries: potential shaping that "rotates the world" (Spong & Bullo 2005; tutorial sec. 6.3).

The feedback K_gamma(q) = G(q) - G(Psi_gamma(q)) replaces gravity's generalized force by that of
gravity rotated by gamma about the lateral axis (tilted toward the walking direction), so the robot
on a ground of slope beta moves as the passive robot on a slope of beta + gamma. The controller is
told the gait to mimic, `gait_slope_deg` (the virtual slope), and the ground's slope,
`ground_slope_deg` (a scenario passes its `scene.slope_deg`), and rotates by their difference,
gamma = gait slope - ground slope: on every ground its gait, measured from the ground normal, is the
passive gait of the virtual slope (its gait on flat ground is that gait rotated by the virtual slope).

K_gamma acts through the actuators; the active domain's contacts absorb the components along the
directions they hold, so u solves B u + J' d_lambda = G(q) - G_gamma(q), a square system: single
support must be fully actuated (checked when the controller is built). Joints listed in `damped_joints` (a light
swing foot's ankle, locked in the hybrid model) get a PD law instead.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from bipedsim.dynamics import Dynamics
from bipedsim.errors import ControllerError, InputError
from bipedsim.schema import Field, Schema
from controllers.base import DAMPED_JOINT_PARAMETERS, ControlInput, Controller, DampedJoints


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
    }

    def __init__(self, robot, params):
        super().__init__(robot, params)
        self.gamma_deg = shaping_rotation_deg(self.params)
        self._rotated = pin.Model(robot.model)
        self._rotated.gravity.linear = rotated_gravity(robot.model, self.gamma_deg)
        self._data, self._rotated_data = robot.model.createData(), self._rotated.createData()
        self.dynamics = Dynamics(robot)
        self.damped = DampedJoints(robot, self.params)
        self._shaping = self.damped.others
        # Full actuation in single support: the shaping actuators and the stance constraints span
        # every generalized direction (checked at the neutral configuration).
        J = self.dynamics.constraint_jacobian(pin.neutral(robot.model), robot.first_domain.constraints)
        A = np.hstack([robot.B[:, self._shaping], J.T])
        if A.shape[0] != A.shape[1] or np.linalg.matrix_rank(A) < A.shape[0]:
            raise InputError(f"key 'controller.type': controller 'symmetry': robot '{robot.name}' is not fully "
                             f"actuated in single support ({len(self._shaping)} shaping actuators and {J.shape[0]} "
                             f"held velocity components for {robot.nv} degrees of freedom)")

    def shaping_force(self, q: np.ndarray) -> np.ndarray:
        """G(q) - G_gamma(q): generalized gravity minus that of the rotated gravity, N or N m."""
        return (pin.computeGeneralizedGravity(self.robot.model, self._data, q)
                - pin.computeGeneralizedGravity(self._rotated, self._rotated_data, q))

    def torques(self, x: ControlInput) -> np.ndarray:
        target = self.shaping_force(x.q)
        J = self.dynamics.constraint_jacobian(x.q, x.domain.constraints)
        try:
            solution = np.linalg.solve(np.hstack([self.robot.B[:, self._shaping], J.T]), target)
        except np.linalg.LinAlgError as exc:
            raise ControllerError("controlled symmetry: singular actuation") from exc
        u = np.zeros(self.robot.nu)
        u[self._shaping] = solution[: len(self._shaping)]
        u[self.damped.actuators] = self.damped.torques(x.q, x.v)
        return u
