"""Kinematic functions of the configuration with their exact velocity gradients and drifts: virtual
constraints h0(q) and phase variables theta(q) that are not joint angles (tutorial sec. 5.1, eq. 53;
sec. 5.5: the sagittal angle of the stance leg, and the frontal distance from the swing foot to the
centre of mass that made the paper's gait stable).

Each function of a relabeled state (stance leg 'left') returns (value, gradient, drift): f(q), the row
G with df/dt = G v, and the drift dG/dt v, d2f/dt2 at zero acceleration, so that d2f/dt2 = G dv/dt +
drift. Point kinematics come from Pinocchio (frame Jacobians, classical accelerations at dv/dt = 0,
the centre of mass and its Jacobian); directions are those of the heading frame (the heading role's
yaw), so that a walker that turns keeps its sagittal and frontal planes.
"""

from __future__ import annotations

import math
from typing import Callable

import mujoco
import numpy as np
import pinocchio as pin

from bipedsim.errors import InputError, ModelError
from bipedsim.model.coordinates import BASE_ANGLES, Coordinate, orientation_terms
from bipedsim.model.robot import Robot

KinematicValue = tuple[float, np.ndarray, float]
"""(f, gradient acting on v, drift) of a scalar kinematic function."""

Vector = tuple[np.ndarray, np.ndarray, np.ndarray]
"""(value (3,), Jacobian (3, nv), drift (3,)) of a point or of a difference of points."""


class Kinematics:
    """Positions, Jacobians and drifts of one relabeled state: `update` sets the state, and the
    Pinocchio passes run once, on the first `point` or `com` asked of it (outputs that are coordinates
    alone need none).

    Args:
        robot: the robot.
        data: Pinocchio data to share with a `Dynamics` (its `.data`): a caller that has run that
            `Dynamics.update_terms` at the state says so (`update(q, v, terms=True)`) and the points
            are read from its pass instead of computed again (a controller's hot path).
    """

    def __init__(self, robot: Robot, data: pin.Data | None = None):
        self.robot, self.model = robot, robot.model
        self.data = robot.model.createData() if data is None else data
        self._zero = np.zeros(robot.nv)
        self.heading = robot.roles.get("heading")  # the heading frame's functions require it
        self.q, self.v = np.zeros(robot.nq), self._zero
        self._computed = False
        self._com: Vector | None = None
        self._coordinates: dict[str, KinematicValue] = {}
        self._orientations: dict[int, tuple] = {}  # per free flyer (its q index): `orientation_terms`

    def update(self, q: np.ndarray, v: np.ndarray, terms: bool = False) -> None:
        """Set the state; `terms`: the shared data holds `Dynamics.update_terms` at it."""
        self.q, self.v, self._computed, self._com = q, v, terms, None
        self._coordinates.clear()
        self._orientations.clear()

    def coordinate(self, c: Coordinate) -> KinematicValue:
        """A coordinate's (value, gradient, drift) at this state, evaluated once per state (the
        heading enters every heading-frame component)."""
        value = self._coordinates.get(c.name)
        if value is None:
            orientation = None
            if c.kind in BASE_ANGLES:  # the base's three angles share one conversion
                orientation = self._orientations.get(c.q_index)
                if orientation is None:
                    orientation = self._orientations[c.q_index] = orientation_terms(self.q, self.v, c.q_index, c.v_index)
            value = self._coordinates[c.name] = c.evaluate(self.q, self.v, orientation)
        return value

    def _compute(self) -> None:
        """Joint Jacobians, frame placements and the accelerations at zero joint acceleration."""
        model, data, q, v = self.model, self.data, self.q, self.v
        pin.computeJointJacobians(model, data, q)
        pin.forwardKinematics(model, data, q, v, self._zero)
        pin.updateFramePlacements(model, data)
        self._computed = True

    def point(self, frame_id: int) -> Vector:
        """A frame's origin, world axes."""
        if not self._computed:
            self._compute()
        model, data, world = self.model, self.data, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J = pin.getFrameJacobian(model, data, frame_id, world)[:3]
        drift = pin.getFrameClassicalAcceleration(model, data, frame_id, world).linear
        return data.oMf[frame_id].translation.copy(), J, np.array(drift)

    def com(self) -> Vector:
        """The centre of mass, world axes (its passes repeat the kinematics at this state: the
        points stay valid)."""
        if self._com is None:
            model, data, q = self.model, self.data, self.q
            J_com = pin.jacobianCenterOfMass(model, data, q).copy()
            pin.centerOfMass(model, data, q, self.v, self._zero)
            self._com = data.com[0].copy(), J_com, data.acom[0].copy()
        return self._com

    def along(self, axis: str, vector: Vector) -> KinematicValue:
        """`heading_component` of a vector at this state."""
        if axis == "vertical":
            return heading_component(axis, None, self.v, vector)
        return heading_component(axis, self.coordinate(self.heading), self.v, vector)


def heading_component(axis: str, heading: KinematicValue | None, v: np.ndarray, vector: Vector) -> KinematicValue:
    """The component of a world vector d on the heading frame's 'forward', 'lateral' or 'vertical' axis,
    u(psi) . d, with psi the heading coordinate, given as its (value, gradient, drift) (`Coordinate.
    evaluate`; None for 'vertical'): the rate and drift carry the heading's own rate and drift
    (du/dpsi = u', d2u/dpsi2 = -u), so the value does not change when the walker turns. The forward
    and lateral components read only the vector's x and y rows (a horizontal vector may have no z)."""
    d, J, drift = vector
    if axis == "vertical":
        return float(d[2]), J[2].copy(), float(drift[2])
    psi, heading_gradient, heading_drift = heading
    psi_dot = float(heading_gradient @ v)
    c, s = math.cos(psi), math.sin(psi)
    (ux, uy), (dux, duy) = ((c, s), (-s, c)) if axis == "forward" else ((-s, c), (-c, -s))  # u and du/dpsi, z = 0
    dx, dy = float(d[0]), float(d[1])
    along, turn = ux * dx + uy * dy, dux * dx + duy * dy
    Jv_x, Jv_y = J[:2] @ v
    gradient = ux * J[0] + uy * J[1] + turn * heading_gradient
    rate_drift = (ux * drift[0] + uy * drift[1] + 2.0 * psi_dot * (dux * Jv_x + duy * Jv_y) - psi_dot**2 * along
                  + turn * heading_drift)
    return along, gradient, float(rate_drift)


def difference(a: Vector, b: Vector) -> Vector:
    """a - b, term by term."""
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


def angle(numerator: KinematicValue, denominator: KinematicValue, v: np.ndarray) -> KinematicValue:
    """atan2(a, b) with its gradient and drift from those of a and b (chain rule to second order)."""
    a, ga, da = numerator
    b, gb, db = denominator
    r2 = a * a + b * b
    a_dot, b_dot = float(ga @ v), float(gb @ v)
    gradient = (b / r2) * ga - (a / r2) * gb
    rate = (b * a_dot - a * b_dot) / r2
    return math.atan2(a, b), gradient, (b * da - a * db) / r2 - 2 * rate * (a * a_dot + b * b_dot) / r2


KinematicFunction = Callable[[Kinematics], KinematicValue]


def stance_leg_angle(robot: Robot) -> KinematicFunction:
    """The sagittal angle of the line from the stance foot to the stance hip, positive with the hip
    ahead of the foot: the tutorial's theta = -q2 - q3/2 (eq. 71), which grows over a step."""
    return _stance_leg(robot, "forward", "stance_leg_angle")


def stance_leg_roll(robot: Robot) -> KinematicFunction:
    """The frontal angle of the line from the stance foot to the stance hip, positive with the hip to
    the left of the foot: with `stance_leg_angle`, the two angles of the stance leg end that the
    tutorial's Fig. 6 calls q1 and q2, which chart the five-link biped's zero dynamics."""
    return _stance_leg(robot, "lateral", "stance_leg_roll")


def _stance_leg(robot: Robot, axis: str, name: str) -> KinematicFunction:
    """atan2 of the stance foot-to-hip line's heading-frame component on `axis` over its height."""
    robot.role("heading", f"the kinematic function '{name}'")
    foot = robot.contact_point("left", key="kinematic outputs").frame_id
    hip = _joint_body_frame(robot, robot.role("hip_roll", "kinematic outputs", leg="left").name)

    def evaluate(k: Kinematics) -> KinematicValue:
        leg = difference(k.point(hip), k.point(foot))
        return angle(k.along(axis, leg), k.along("vertical", leg), k.v)
    return evaluate


def _joint_body_frame(robot: Robot, joint: str) -> int:
    """The Pinocchio frame of the body that a joint moves, whose origin is the joint's anchor (Pinocchio
    merges a body's joints into one, so the joint itself has no frame)."""
    m = robot.mj_model
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)
    if np.any(m.jnt_pos[jid] != 0):
        raise ModelError(f"robot '{robot.name}': joint '{joint}' is not at its body's origin; the stance leg "
                         "angle measures from the hip joint's body frame")
    return robot.frame_id(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.jnt_bodyid[jid]), "kinematic outputs")


def swing_foot_com_frontal(robot: Robot) -> KinematicFunction:
    """The swing foot's lateral position from the centre of mass in the heading frame, m: the output
    that replaced the step width's hip roll and made the tutorial's gait stable (sec. 5.5)."""
    robot.role("heading", "the kinematic function 'swing_foot_com_frontal'")
    foot = robot.contact_point("right", key="kinematic outputs").frame_id

    def evaluate(k: Kinematics) -> KinematicValue:
        return k.along("lateral", difference(k.point(foot), k.com()))
    return evaluate


FUNCTIONS: dict[str, Callable[[Robot], KinematicFunction]] = {
    "stance_leg_angle": stance_leg_angle,
    "stance_leg_roll": stance_leg_roll,
    "swing_foot_com_frontal": swing_foot_com_frontal,
}
"""Kinematic functions by the name a scenario gives them."""


def coordinate_function(coordinate: Coordinate) -> KinematicFunction:
    """A joint or floating-base coordinate (`bipedsim.model.coordinates`) as a kinematic function."""
    def evaluate(k: Kinematics) -> KinematicValue:
        return k.coordinate(coordinate)
    return evaluate


def kinematic_function(robot: Robot, name: str, key: str) -> KinematicFunction:
    """A named kinematic function (FUNCTIONS) or, for any other name, that coordinate (a joint, or
    `base.roll`, `base.pitch`, `base.yaw`, `base.height`) of the relabeled robot."""
    if name in FUNCTIONS:
        return FUNCTIONS[name](robot)
    if name not in robot.joint_names and not name.startswith("base."):
        raise InputError(f"key '{key}': robot '{robot.name}' has no joint '{name}' and there is no kinematic function "
                         f"of that name; its joints: {', '.join(robot.joint_names)}; kinematic functions: "
                         f"{', '.join(FUNCTIONS)}")
    try:
        return coordinate_function(robot.coordinate(name, key))
    except ModelError as exc:
        raise InputError(str(exc)) from None
