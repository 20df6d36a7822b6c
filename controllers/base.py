"""The controller interface: every controller family implements `torques` and nothing about engines.

A controller sees a state, not a simulator (DESIGN principle 3): Pinocchio coordinates relabeled so
that the stance leg is the model's 'left' leg (tutorial Remark 14), the physical stance leg, time and
phase, and the active domain of the robot's domain table (`bipedsim.model.domains`), whose
constraints are those of the dynamics a controller inverts. The same object runs inside the MuJoCo
loop and the idealized hybrid model. Controllers import the model and dynamics layers only.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

import numpy as np

from bipedsim.errors import ControllerError, InputError
from bipedsim.model.domains import Domain
from bipedsim.model.robot import Robot
from bipedsim.schema import Field, Schema, validate


@dataclass(slots=True)
class ControlInput:
    """What a controller may use.

    Attributes:
        t: simulation time, s.
        q, v: Pinocchio configuration and velocity, relabeled so the stance leg is 'left'.
        stance: the physical stance leg, 'left' or 'right'.
        step: index of the current step (0 for the first).
        step_time: time since the step began, s.
        domain: the active domain (relabeled frame); its `constraints` hold in the dynamics.
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    stance: str
    step: int
    step_time: float
    domain: Domain


NUMERICAL_FAILURES = (ControllerError, np.linalg.LinAlgError, FloatingPointError)
"""What a controller raises when its numerics fail: the engines end the walk as a fall that quotes it.
Any other exception is a bug and propagates."""


def _physical_torques(robot: Robot, u: np.ndarray, stance: str, at_fault) -> str:
    """'name = value N m' of the physical actuators whose torques in u (relabeled, physical stance leg
    `stance`) are `at_fault`."""
    physical = robot.mirror.u(u) if stance == "right" else u
    names = robot.actuator_limits()  # keyed by actuator name, in actuator order
    return ", ".join(f"{name} = {x:g} N m" for name, x in zip(names, physical) if at_fault(x))


def non_finite_torque(robot: Robot, u: np.ndarray, stance: str) -> str:
    """A fall's reason for torques u whose u.u is not finite: the actuators at fault, by name."""
    return f"non-finite torque from the controller: {_physical_torques(robot, u, stance, lambda x: not math.isfinite(x * x))}"


def excessive_torque(robot: Robot, u: np.ndarray, stance: str, limit: float) -> str:
    """A fall's reason for torques u beyond the scenario's stop limit: the actuators at fault, by name."""
    return (f"the controller asked for {_physical_torques(robot, u, stance, lambda x: abs(x) > limit)}, beyond "
            f"stop.max_torque_Nm = {limit:g}")


DAMPED_JOINT_PARAMETERS: Schema = {
    "damped_joints": Field(list, item=str, default=[],
                           doc="actuated joints held by a PD law instead (relabeled frame, e.g. the swing ankle)"),
    "kp": Field(float, default=0.05, minimum=0.0, doc="PD stiffness of the damped joints, N m/rad"),
    "kd": Field(float, default=0.002, minimum=0.0, doc="PD damping of the damped joints, N m s/rad"),
}
"""Parameters of `DampedJoints`, for controllers that leave some joints to it."""


class DampedJoints:
    """Joints held near zero by a PD law on their own motors: a light swing foot's ankle, which the
    hybrid model locks and whose rotation does not matter; or the ankle springs of the kneed biped
    (tutorial sec. 6.3, K^Theta with Theta_0 = 0)."""

    def __init__(self, robot: Robot, joints: list[str], kp: float, kd: float, key: str = "controller.params.damped_joints"):
        self.kp, self.kd = kp, kd
        actuators, self._q, self._v = [], [], []
        for name in joints:
            iq, iv = robot.parameter_joint(name, key)
            columns = np.flatnonzero(np.abs(robot.B[iv]) > 0)
            if len(columns) != 1 or np.count_nonzero(robot.B[:, columns[0]]) != 1:
                raise InputError(f"key '{key}': joint '{name}' needs a motor of its own")
            actuators.append(int(columns[0]))
            self._q.append(iq)
            self._v.append(iv)
        self.actuators = np.array(actuators, dtype=int)
        self.others = np.setdiff1d(np.arange(robot.nu), self.actuators)
        """The actuators left to the controller's own law."""

    @classmethod
    def from_params(cls, robot: Robot, params: Mapping[str, Any]) -> "DampedJoints":
        """The damped joints of `DAMPED_JOINT_PARAMETERS`."""
        return cls(robot, params["damped_joints"], params["kp"], params["kd"])

    def torques(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """PD torques of the damped joints' motors, in the order of `actuators`."""
        return -self.kp * q[self._q] - self.kd * v[self._v]


class Controller(ABC):
    """Base class of all controllers.

    Subclasses declare their parameters as a schema (validated like the scenario file that sets
    them) and return actuator torques for the relabeled robot.
    """

    parameters: ClassVar[Schema] = {}
    """Parameter schema: name -> `bipedsim.schema.Field`."""

    def __init__(self, robot: Robot, params: Mapping[str, Any]):
        self.robot = robot
        # Scenarios validate their parameters with the file named; this fills in defaults for direct use.
        self.params = validate(dict(params), type(self).parameters, f"{type(self).__name__} parameters",
                               "controller.params.")

    @abstractmethod
    def torques(self, x: ControlInput) -> np.ndarray:
        """Actuator torques u (robot.nu,) in N m, for the relabeled robot (stance leg = 'left')."""

    def virtual_constraints(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(y, dy/dt) of the controller's virtual constraints at a relabeled state, for recordings;
        None for a controller without outputs."""
        return None

    def reset(self) -> None:
        """Forget what earlier steps left behind (called as a MuJoCo run starts): a run, and so each
        evaluation of MuJoCo's return map, then depends on its initial state alone."""

    def on_impact(self, x: ControlInput) -> None:
        """Called at every footstrike with the relabeled pre-impact state (stance 'left', the landing
        leg 'right'): the hybrid model's state at the guard, MuJoCo's at the contact onset. Unlike the
        post-impact state of a soft impact, it is one well-defined instant on both engines."""

    def on_footstrike(self, x: ControlInput) -> None:
        """Called once per step with the relabeled post-impact state (e.g. to update gait parameters):
        the hybrid model's state just after the impact; in MuJoCo the same rigid impact's image of the
        pre-impact state at the contact onset (a soft impact has no single post-impact instant: it
        takes milliseconds), or, for a run's first step from a post-impact state, that state once the
        walker stands on one foot."""
