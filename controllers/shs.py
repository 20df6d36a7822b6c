"""Symmetric-hybrid-system walking with asymmetries (Razavi et al. 2017, Examples 27-28, Remark 29).

Six outputs, driven to zero by input-output linearization from the stance-constrained Pinocchio
dynamics (eq. 52: u = (A M^-1 B)^-1 (...)):

    y1 = (theta_r, theta_p - theta_p^d, q3)                        (eqs. 48-49: torso upright in roll,
                                                                    leaning theta_p^d forward; stance knee straight)
    y2 = (x_FH + x0, y_FH + y0, q6 - q6^d)                          (eq. 58: swing-foot placement, swing knee)

with x_FH, y_FH the hip's position relative to the swing foot (the swing foot lands x0 ahead of the
hip and y0 out to its side), q6^d > 0 lifting the swing foot until the step is `knee_straight_at` done
(the paper's first half; the swing leg then lands straight, as the stance leg stands), and the
placement outputs converging at the rate k (y2_dot -> -k y2). With `swing = "scissor"` the swing leg
instead mirrors the stance leg about the vertical, y2 = (q4 + q1, q5 + q2, q6) in absolute leg angles
(eq. 50): the outputs of Examples 19 and 27, whose zero dynamics is symmetric (Proposition 20,
`bipedsim.shs.HipZeroDynamics`). The torso lean theta_p^d is the
energy-injecting asymmetry; the impact loses energy. Remark 29's event-based law sets the next step's
x0 = x0_shs + k_K (K - K_0) from the kinetic energy K at the start of each step (eq. 59).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from bipedsim.dynamics import Dynamics, FrameContact
from bipedsim.errors import SimulationError
from bipedsim.schema import Field
from controllers.base import ControlInput, Controller, stance_constraints


class SHSController(Controller):
    """Torso posture, straight stance knee, swing-foot placement; see the module doc."""

    parameters = {
        "x0": Field(float, positive=True, doc="x0 of the (x0, y0)-invariant gait: swing foot ahead of the hip at impact, m"),
        "y0": Field(float, positive=True, doc="y0: swing foot out from the hip at impact, m"),
        "pitch": Field(float, default=0.0, minimum=-0.5, maximum=0.5, doc="theta_p^d, torso lean forward, rad"),
        "knee_lift": Field(float, default=0.3, minimum=0.0, doc="peak of q6^d, the swing knee's bend, rad"),
        "knee_straight_at": Field(float, default=0.7, minimum=0.1, maximum=1.0,
                                  doc="step progress s from which q6^d = 0: the swing leg lands straight"),
        "omega": Field(float, default=20.0, positive=True, doc="natural frequency of the posture and knee outputs, rad/s"),
        "k": Field(float, default=8.0, positive=True, doc="rate at which the swing-foot placement converges, 1/s"),
        "swing": Field(str, default="placement", choices=("placement", "scissor"),
                       doc="placement: eq. 58 (Example 28); scissor: the swing leg mirrors the stance leg about "
                           "the vertical, y2 = (q4 + q1, q5 + q2, q6) (eq. 50, Examples 19 and 27)"),
        "energy_gain": Field(float, default=0.0, doc="k of eq. 59: m per J/kg of step-start kinetic energy error"),
        "energy_reference": Field(float, default=0.0, minimum=0.0, doc="K_0 of eq. 59, J/kg"),
    }

    def __init__(self, robot, params):
        super().__init__(robot, params)
        self.dynamics = Dynamics(robot)
        self.constraints = stance_constraints(robot)
        self.x0 = self.params["x0"]
        names = ("theta_r", "theta_p", "knee_left", "knee_right", "hip_roll_left", "hip_roll_right",
                 "hip_pitch_left", "hip_pitch_right")
        self._q = {n: robot.joint_index(n, "controller (model joints)")[0] for n in names}
        self._v = {n: robot.joint_index(n, "controller (model joints)")[1] for n in names}
        frame = lambda label, frame_id: FrameContact(label=label, kind="point", frame_id=frame_id, rows=(0, 1),
                                                     local_axes=False)
        self._swing_foot = frame("swing foot", robot.legs["right"].frame_id)
        self.hip_point = frame("hip", robot.hip_frame_id)
        self._stance_foot = robot.legs["left"].frame_id
        self._mass = float(sum(i.mass for i in robot.model.inertias))

    def _positions(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World positions of the hip, the stance foot and the swing foot (one kinematics pass)."""
        data = self.dynamics.data
        pin.framesForwardKinematics(self.robot.model, data, q)
        return tuple(data.oMf[f].translation.copy()
                     for f in (self.robot.hip_frame_id, self._stance_foot, self._swing_foot.frame_id))

    def _progress(self, hip: np.ndarray, stance_foot: np.ndarray) -> float:
        """s in [0, 1]: the hip's way from x = -x0 to x = +x0 relative to the stance foot."""
        return min(max((hip[0] - stance_foot[0] + self.x0) / (2.0 * self.x0), 0.0), 1.0)

    def outputs(self, q: np.ndarray, v: np.ndarray):
        """(y, dy/dt, J, drift) with dy/dt = J v and d2y/dt2 = J a + drift, for the six outputs."""
        p, nv = self.params, self.robot.nv
        J = np.zeros((6, nv))
        for row, name in enumerate(("theta_r", "theta_p", "knee_left")):
            J[row, self._v[name]] = 1.0
        J[5, self._v["knee_right"]] = 1.0
        drift = np.zeros(6)
        posture = [q[self._q["theta_r"]], q[self._q["theta_p"]] - p["pitch"], q[self._q["knee_left"]]]
        if p["swing"] == "scissor":
            # Absolute leg angles (torso angle + hip angle) mirrored about the vertical (eq. 50).
            qi, vi = self._q, self._v
            J[3, [vi["hip_pitch_left"], vi["hip_pitch_right"], vi["theta_p"]]] = (1.0, 1.0, 2.0)
            J[4, [vi["hip_roll_left"], vi["hip_roll_right"], vi["theta_r"]]] = (1.0, 1.0, 2.0)
            y = np.array(posture + [q[qi["hip_pitch_left"]] + q[qi["hip_pitch_right"]] + 2 * q[qi["theta_p"]],
                                    q[qi["hip_roll_left"]] + q[qi["hip_roll_right"]] + 2 * q[qi["theta_r"]],
                                    q[qi["knee_right"]]])
            return y, J @ v, J, drift
        J_pair, drift_pair = self.dynamics.jacobian_and_drift(q, v, (self.hip_point, self._swing_foot))
        J[3:5] = J_pair[:2] - J_pair[2:]
        drift[3:5] = drift_pair[:2] - drift_pair[2:]
        hip, stance_foot, swing_foot = self._positions(q)
        hip_minus_foot = hip - swing_foot
        progress = self._progress(hip, stance_foot)
        knee_target = p["knee_lift"] * math.sin(math.pi * min(progress / p["knee_straight_at"], 1.0))
        y = np.array(posture + [hip_minus_foot[0] + self.x0, hip_minus_foot[1] - self.params["y0"],
                                q[self._q["knee_right"]] - knee_target])
        return y, J @ v, J, drift

    def torques(self, x: ControlInput) -> np.ndarray:
        p = self.params
        y, dy, J, drift = self.outputs(x.q, x.v)
        w, k = p["omega"], p["k"]
        target = -w**2 * y - 2.0 * w * dy
        if p["swing"] == "placement":
            # Swing-foot placement: dy/dt -> -k y, reached with the damping of the other outputs (eq. 58).
            target[3:5] = -k * dy[3:5] - 2.0 * w * (dy[3:5] + k * y[3:5])
        a0, A = self.dynamics.acceleration_map(x.q, x.v, self.robot.B, self.constraints)
        decoupling = J @ A
        try:
            return np.linalg.solve(decoupling, target - J @ a0 - drift)
        except np.linalg.LinAlgError as exc:
            raise SimulationError(f"SHS controller: singular decoupling matrix at t = {x.t:.4f} s") from exc

    def on_footstrike(self, x: ControlInput) -> None:
        """Remark 29, eq. 59: x0 from the step-start kinetic energy per unit mass."""
        p = self.params
        if p["energy_gain"]:
            K = 0.5 * x.v @ self.dynamics.mass_matrix(x.q) @ x.v / self._mass
            self.x0 = p["x0"] + p["energy_gain"] * (K - p["energy_reference"])
