"""Hybrid zero dynamics: virtual constraints enforced by input-output linearization (tutorial sec. 5).

Outputs y = h0(q) - h_d(theta) - h_c(theta) (eqs. 53, 66): h0 selects the controlled joints, h_d is a
Bézier polynomial of the phase variable theta = c' q (`controllers.bezier`), and h_c is the deadbeat
correction of Morris & Grizzle (tutorial sec. 5.3, eq. 62): at each impact it takes the post-impact
output error and its derivative and blends them to zero by `deadbeat_fraction` of the step, so the
post-impact state lies on the zero dynamics manifold and that manifold is hybrid invariant
(Theorem 15). The feedback is eq. 57-58,

    u = (L_g L_f h)^-1 (-L_f^2 h - K_p / eps^2 y - K_d / eps dy/dt),

with L_g L_f h and L_f^2 h from the Pinocchio dynamics under the active domain's constraints.
"""

from __future__ import annotations

import numpy as np

from bipedsim.dynamics import Dynamics
from bipedsim.errors import ControllerError, InputError
from bipedsim.schema import Field
from controllers.base import ControlInput, Controller
from controllers.bezier import Bezier


class HZDController(Controller):
    """Bézier virtual constraints with a deadbeat post-impact correction; see the module doc."""

    parameters = {
        "outputs": Field(list, item=str, doc="controlled joints, in the relabeled frame (stance = left)"),
        "phase": Field(dict, doc="phase variable theta = sum of coefficient x joint angle, by joint"),
        "theta_plus": Field(float, doc="phase at the start of a step, rad"),
        "theta_minus": Field(float, doc="phase at the end of a step, rad"),
        "bezier": Field(list, item=list, doc="Bézier coefficients of h_d, one list per output, rad"),
        "epsilon": Field(float, default=0.05, positive=True, doc="time scale of the output convergence, s"),
        "kp": Field(float, default=1.0, positive=True, doc="K_p of eq. 57"),
        "kd": Field(float, default=2.0, positive=True, doc="K_d of eq. 57"),
        "deadbeat_fraction": Field(float, default=0.5, minimum=0.0, maximum=1.0,
                                   doc="share of the step over which the post-impact correction fades (0: none)"),
    }

    def __init__(self, robot, params):
        super().__init__(robot, params)
        p = self.params
        if len(p["bezier"]) != len(p["outputs"]) or len({len(row) for row in p["bezier"]}) != 1 or len(p["bezier"][0]) < 2:
            raise InputError("key 'controller.params.bezier': expected one list of at least 2 coefficients per "
                             f"output, all of one length ({len(p['outputs'])} outputs)")
        if robot.nu != len(p["outputs"]):
            raise InputError(f"key 'controller.params.outputs': robot '{robot.name}' has {robot.nu} actuators, "
                             f"so it takes {robot.nu} outputs; got {len(p['outputs'])}")
        if p["theta_plus"] == p["theta_minus"]:
            raise InputError("key 'controller.params.theta_minus': must differ from theta_plus")
        self.dynamics = Dynamics(robot)
        indices = [robot.parameter_joint(name, "controller.params.outputs") for name in p["outputs"]]
        self.output_q_index = np.array([iq for iq, _ in indices])
        """q indices of the controlled joints."""
        self._H0_v = np.zeros((len(indices), robot.nv))
        self._H0_v[np.arange(len(indices)), [iv for _, iv in indices]] = 1.0
        self._c_q, self._c_v = np.zeros(robot.nq), np.zeros(robot.nv)
        for joint, coefficient in p["phase"].items():
            iq, iv = robot.parameter_joint(joint, f"controller.params.phase.{joint}")
            self._c_q[iq], self._c_v[iv] = coefficient, coefficient
        self.bezier = Bezier(np.array(p["bezier"]))
        self._span = p["theta_minus"] - p["theta_plus"]
        self._correction = np.zeros((2, len(indices)))  # post-impact (error, d error / ds)
        self.reset()

    # ------------------------------------------------------------------------ outputs
    def phase(self, q: np.ndarray) -> float:
        return float(self._c_q @ q)

    def _desired(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """h_d + h_c and their first and second derivatives with respect to theta."""
        value, first, second = self.bezier(s), self.bezier.derivative(s), self.bezier.second_derivative(s)
        fade = self.params["deadbeat_fraction"]
        if fade > 0 and s < self._s0 + fade:
            # Cubic Hermite in sigma = s / fade from (e0, e0') at sigma = 0 to (0, 0) at sigma = 1.
            sigma = max(s - self._s0, 0.0) / fade
            e0, de0 = self._correction[0], self._correction[1] * fade  # d/dsigma = fade * d/ds
            h00, h10 = 2 * sigma**3 - 3 * sigma**2 + 1, sigma**3 - 2 * sigma**2 + sigma
            d00, d10 = 6 * sigma**2 - 6 * sigma, 3 * sigma**2 - 4 * sigma + 1
            dd00, dd10 = 12 * sigma - 6, 6 * sigma - 4
            value = value + h00 * e0 + h10 * de0
            first = first + (d00 * e0 + d10 * de0) / fade
            second = second + (dd00 * e0 + dd10 * de0) / fade**2
        return value, first / self._span, second / self._span**2

    def virtual_constraints(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.outputs(q, v)[:2]

    def outputs(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(y, dy/dt, J_y, d2h/dtheta2) of the virtual constraints at a relabeled state."""
        s = (self.phase(q) - self.params["theta_plus"]) / self._span
        h, dh, ddh = self._desired(s)
        J_y = self._H0_v - np.outer(dh, self._c_v)
        return q[self.output_q_index] - h, J_y @ v, J_y, ddh

    # ------------------------------------------------------------------------ control
    def torques(self, x: ControlInput) -> np.ndarray:
        y, dy, J_y, ddh = self.outputs(x.q, x.v)
        a0, A = self.dynamics.acceleration_map(x.q, x.v, self.robot.B, x.domain.constraints)
        decoupling = J_y @ A  # L_g L_f h
        if abs(np.linalg.det(decoupling)) < 1e-12:
            raise ControllerError("HZD decoupling matrix L_g L_f h is singular")
        theta_dot = float(self._c_v @ x.v)
        eps, p = self.params["epsilon"], self.params
        drift = J_y @ a0 - ddh * theta_dot**2  # L_f^2 h
        return np.linalg.solve(decoupling, -drift - p["kp"] / eps**2 * y - p["kd"] / eps * dy)

    def reset(self) -> None:
        self._correction[:] = 0.0
        self._s0 = 0.0  # s at the last impact: where the correction starts

    def on_footstrike(self, x: ControlInput) -> None:
        """Deadbeat correction: the post-impact output error and its phase derivative (eq. 62)."""
        self._correction[:] = 0.0
        y, dy, _, _ = self.outputs(x.q, x.v)
        self._s0 = (self.phase(x.q) - self.params["theta_plus"]) / self._span
        theta_dot = float(self._c_v @ x.v)
        if self.params["deadbeat_fraction"] > 0 and abs(theta_dot) > 1e-9:
            self._correction[0], self._correction[1] = y, dy / theta_dot * self._span
