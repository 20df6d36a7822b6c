"""Scalar coordinates of a robot's configuration: what section coordinates and roles name.

A coordinate is a hinge or slide joint, or one of the floating base's orientation angles and its
height:

  * `base.roll`, `base.pitch`, `base.yaw`: Z-Y-X Euler angles of the base frame in the world,
    R_WB = Rz(yaw) Ry(pitch) Rx(roll) (Pinocchio's `rpy` convention; singular at pitch = +-pi/2);
  * `base.height`: the world z of the base frame's origin.

Their rates are time derivatives (Euler rates, not angular velocity components), so that (value,
rate) pairs form a state: rate = J(q) v and d(rate)/dt = J(q) a + drift(q, v), with Pinocchio's
free-flyer v = (v_B, omega_B) in the base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

JOINT = "joint"
BASE_COORDINATES = {"base.roll": "roll", "base.pitch": "pitch", "base.yaw": "yaw", "base.height": "height"}
"""Names of the floating base's coordinates, by the kind they have."""
_AXIS = {"roll": 0, "pitch": 1, "yaw": 2}
BASE_ANGLES = tuple(_AXIS)
"""The kinds of the base's orientation angles."""
_LOCAL = pin.ReferenceFrame.LOCAL


def base_rpy(q: np.ndarray, iq: int) -> np.ndarray:
    """(roll, pitch, yaw) of a free flyer whose configuration starts at q[iq]."""
    return pin.rpy.matrixToRpy(pin.Quaternion(q[iq + 3:iq + 7]).toRotationMatrix())


def set_base_rpy(q: np.ndarray, iq: int, rpy: np.ndarray) -> None:
    """Set a free flyer's orientation (in place) from Z-Y-X Euler angles."""
    q[iq + 3:iq + 7] = pin.Quaternion(pin.rpy.rpyToMatrix(*rpy)).coeffs()


@dataclass(frozen=True)
class Coordinate:
    """One scalar coordinate; see the module doc.

    Attributes:
        name: the joint's name or one of BASE_COORDINATES.
        kind: JOINT, 'roll', 'pitch', 'yaw' or 'height'.
        q_index, v_index: a joint's indices in q and v; for the base, the free flyer's first indices.
        nv: size of v (the length of a Jacobian row).
    """

    name: str
    kind: str
    q_index: int
    v_index: int
    nv: int

    @property
    def is_joint(self) -> bool:
        return self.kind == JOINT

    def value(self, q: np.ndarray) -> float:
        if self.kind == JOINT:
            return float(q[self.q_index])
        if self.kind == "height":
            return float(q[self.q_index + 2])
        return float(base_rpy(q, self.q_index)[_AXIS[self.kind]])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """J(q) (nv,): rate = J v."""
        return self.evaluate(q, None)[1]

    def rate(self, q: np.ndarray, v: np.ndarray) -> float:
        if self.kind == JOINT:
            return float(v[self.v_index])
        return float(self.jacobian(q) @ v)

    def drift(self, q: np.ndarray, v: np.ndarray) -> float:
        """d(rate)/dt at zero acceleration: dJ/dt v."""
        return self.evaluate(q, v)[2]

    def evaluate(self, q: np.ndarray, v: np.ndarray | None,
                 orientation: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> tuple[float, np.ndarray, float]:
        """(value, J, drift) at once (a controller's hot path); without v, the drift is NaN. For a
        base angle, `orientation` may give the base's `orientation_terms` at (q, v), shared by its
        three angles."""
        iq, iv = self.q_index, self.v_index
        J = np.zeros(self.nv)
        if self.kind == JOINT:
            J[iv] = 1.0
            return float(q[iq]), J, 0.0
        if self.kind == "height":  # d/dt (R v_B) = R (omega x v_B) + R dv_B/dt
            R = pin.Quaternion(q[iq + 3:iq + 7]).toRotationMatrix()
            J[iv:iv + 3] = R[2]
            drift = math.nan if v is None else float(R[2] @ np.cross(v[iv + 3:iv + 6], v[iv:iv + 3]))
            return float(q[iq + 2]), J, drift
        axis = _AXIS[self.kind]
        rpy, E_inverse, rpy_drift = orientation or orientation_terms(q, v, iq, iv)
        J[iv + 3:iv + 6] = E_inverse[axis]
        return float(rpy[axis]), J, math.nan if rpy_drift is None else float(rpy_drift[axis])


def orientation_terms(q: np.ndarray, v: np.ndarray | None, iq: int,
                      iv: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(rpy, E^-1, rpy drift) of the free flyer whose configuration starts at q[iq] and velocity at
    v[iv]: its Z-Y-X Euler angles, the map E^-1 from its body angular velocity to their rates, and
    their second derivative at zero acceleration (None without v): omega = E(rpy) rpy_dot, so
    rpy_ddot = E^-1 (omega_dot - dE/dt rpy_dot)."""
    rpy = base_rpy(q, iq)
    E_inverse = pin.rpy.computeRpyJacobianInverse(rpy, _LOCAL)
    if v is None:
        return rpy, E_inverse, None
    rpy_dot = E_inverse @ v[iv + 3:iv + 6]
    E_dot = pin.rpy.computeRpyJacobianTimeDerivative(rpy, rpy_dot, _LOCAL)
    return rpy, E_inverse, -(E_inverse @ E_dot @ rpy_dot)


def set_values(q: np.ndarray, coordinates: list[Coordinate] | tuple[Coordinate, ...], values) -> None:
    """Set coordinates' values in a configuration (in place); the base angles not given keep theirs."""
    rpy_updates: dict[int, dict[int, float]] = {}
    for c, x in zip(coordinates, values):
        if c.kind == JOINT:
            q[c.q_index] = x
        elif c.kind == "height":
            q[c.q_index + 2] = x
        else:
            rpy_updates.setdefault(c.q_index, {})[_AXIS[c.kind]] = float(x)
    for iq, updates in rpy_updates.items():
        rpy = base_rpy(q, iq)
        for axis, x in updates.items():
            rpy[axis] = x
        set_base_rpy(q, iq, rpy)
