"""Symmetric-hybrid-system walking with asymmetries (Razavi et al. 2017, Examples 27-28, Remark 29).

Six outputs, driven to zero by input-output linearization from the Pinocchio dynamics under the
active domain's constraints (eq. 52: u = (A M^-1 B)^-1 (...)):

    y1 = (theta_r, theta_p - theta_p^d, q3)                        (eqs. 48-49: torso upright in roll,
                                                                    leaning theta_p^d forward; stance knee straight)
    y2 = (x_FH + x0, y_FH + y0, q6 - q6^d)                          (eq. 58: swing-foot placement, swing knee)

with x_FH, y_FH the hip's position relative to the swing foot in the pelvis's heading frame (the swing
foot lands x0 ahead of the hip and y0 out to its side; no output holds the heading, so the outputs
turn with it), q6^d > 0 bending the swing knee until the step is `knee_straight_at` done (the paper's
first half; the swing leg then lands straight, as the stance leg stands), and the placement outputs
converging at the rate k (critically damped: y2_ddot = -k^2 y2 - 2 k y2_dot). With `swing = "scissor"` the swing leg
instead mirrors the stance leg about the vertical, y2 = (q4 + q1, q5 + q2, q6) in absolute leg angles
(eq. 50): the outputs of Examples 19 and 27, whose zero dynamics is symmetric (Proposition 20,
`bipedsim.theory.shs.HipZeroDynamics`). The torso lean theta_p^d is the energy-injecting asymmetry;
the impact loses energy. Remark 29's event-based law sets the next step's
x0 = x0_shs + k_K (K - K_0) from the kinetic energy K at the start of each step (eq. 59), as the rigid
impact gives it from the pre-impact state.

The coordinates come from the robot's roles (robot.toml): `heading`, `torso_roll`, `torso_pitch`, and
per leg `hip_roll`, `hip_pitch` and `knee` (joints or floating-base coordinates).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from bipedsim.dynamics import Dynamics
from bipedsim.dynamics.kinematics import Kinematics, heading_component
from bipedsim.errors import ControllerError, InputError, ModelError
from bipedsim.model.constraints import FrameContact
from bipedsim.schema import Field
from controllers.base import ControlInput, Controller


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
        self._coordinates = Kinematics(robot)  # the outputs' coordinates, the base's angles converted once per state
        self.reset()
        user = "controller 'shs'"
        try:  # a robot without these roles cannot take this controller: the scenario's controller.type is at fault
            self.heading = robot.role("heading", user)
            self.torso_roll, self.torso_pitch = robot.role("torso_roll", user), robot.role("torso_pitch", user)
            self.hip_roll = {leg: robot.role("hip_roll", user, leg) for leg in ("left", "right")}
            self.hip_pitch = {leg: robot.role("hip_pitch", user, leg) for leg in ("left", "right")}
            self.knee = {leg: robot.role("knee", user, leg) for leg in ("left", "right")}
        except ModelError as exc:
            raise InputError(f"key 'controller.type': {exc}") from exc
        frame = lambda label, frame_id: FrameContact(label=label, kind="point", frame_id=frame_id, rows=(0, 1),
                                                     local_axes=False)
        self._swing_foot = frame("swing foot", robot.legs["right"].frame_id)
        self._stance_foot = frame("stance foot", robot.legs["left"].frame_id)
        self.hip_point = frame("hip", robot.hip_frame_id)
        self._landing = robot.relabeling_domain.impact  # the footstrike's impact

    def _positions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World positions of the hip, the swing foot and the stance foot, from the dynamics' last
        `update_terms`."""
        data = self.dynamics.data
        return tuple(data.oMf[f.frame_id].translation for f in (self.hip_point, self._swing_foot, self._stance_foot))

    def virtual_constraints(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.outputs(q, v)[:2]

    def outputs(self, q: np.ndarray, v: np.ndarray):
        """(y, dy/dt, J, drift) with dy/dt = J v and d2y/dt2 = J a + drift, for the six outputs; leaves
        the dynamics' `update_terms` at (q, v) for `torques`."""
        self.dynamics.update_terms(q, v)
        p, nv = self.params, self.robot.nv
        J = np.zeros((6, nv))
        drift = np.zeros(6)
        k = self._coordinates
        k.update(q, v)
        values = {}
        for row, c in ((0, self.torso_roll), (1, self.torso_pitch), (2, self.knee["left"]), (5, self.knee["right"])):
            values[c.name], J[row], drift[row] = k.coordinate(c)
        posture = [values[self.torso_roll.name], values[self.torso_pitch.name] - p["pitch"], values[self.knee["left"].name]]
        if p["swing"] == "scissor":
            # Absolute leg angles (torso angle + hip angle) mirrored about the vertical (eq. 50).
            y = [0.0, 0.0]
            for row, (hip, torso) in enumerate(((self.hip_pitch, self.torso_pitch), (self.hip_roll, self.torso_roll))):
                parts = [k.coordinate(c) for c in (hip["left"], hip["right"], torso)]
                J[3 + row] = sum(w * part[1] for w, part in zip((1.0, 1.0, 2.0), parts))
                drift[3 + row] = sum(w * part[2] for w, part in zip((1.0, 1.0, 2.0), parts))
                y[row] = parts[0][0] + parts[1][0] + 2 * parts[2][0]
            return np.array(posture + y + [values[self.knee["right"].name]]), J @ v, J, drift
        # Hip minus swing foot and hip minus stance foot, horizontal, in the pelvis heading frame.
        frames = (self.hip_point, self._swing_foot, self._stance_foot)
        J_points, drift_points = self.dynamics.held_rows(frames)
        positions = self._positions()
        pairs = [self._in_heading_frame(v, positions[0] - positions[i], J_points[:2] - J_points[2 * i:2 * i + 2],
                                        drift_points[:2] - drift_points[2 * i:2 * i + 2]) for i in (1, 2)]
        (swing_offset, J[3:5], drift[3:5]), (stance_offset, J_stance, drift_stance) = pairs
        # q6^d depends on q through the step progress s: its derivatives enter the swing-knee row, so
        # the knee tracks the lift instead of lagging behind it.
        knee_target, slope, curvature = self._knee_target((stance_offset[0] + self.x0) / (2.0 * self.x0))
        ds_dq, ds_drift = J_stance[0] / (2.0 * self.x0), drift_stance[0] / (2.0 * self.x0)
        J[5] -= slope * ds_dq
        drift[5] += -slope * ds_drift - curvature * (ds_dq @ v) ** 2
        y = np.array(posture + [swing_offset[0] + self.x0, swing_offset[1] - self.params["y0"],
                                values[self.knee["right"].name] - knee_target])
        return y, J @ v, J, drift

    def _in_heading_frame(self, v, offset, J_offset, drift_offset):
        """A world-horizontal vector p (with dp/dt = J v, d2p/dt2 = J a + drift) in the pelvis heading
        frame, forward and lateral (`heading_component`), with its Jacobian and drift: the outputs do
        not change when the walker turns about the vertical (in world axes MuJoCo's pelvis turned
        1.5 rad in 120 steps)."""
        vector = (offset, J_offset, drift_offset)
        heading = self._coordinates.coordinate(self.heading)
        rows = [heading_component(axis, heading, v, vector) for axis in ("forward", "lateral")]
        return tuple(np.array([row[i] for row in rows]) for i in range(3))

    def _knee_target(self, progress: float) -> tuple[float, float, float]:
        """q6^d and its first two derivatives in s: knee_lift sin^3(pi s / knee_straight_at) until the
        swing leg straightens, then 0. Its value, slope and curvature vanish at both ends: a kink or a
        step in the commanded knee acceleration would fall on a control tick, not on the crossing,
        and make the return map rough. (sin^4 bent the knee too late: the rear foot, swung forward
        straight, dipped 0.5 mm below the ground at 15 % of the step on the rigid model.)"""
        p = self.params
        end = p["knee_straight_at"]
        if not 0.0 < progress < end:
            return 0.0, 0.0, 0.0
        rate = math.pi / end
        sin, cos = math.sin(rate * progress), math.cos(rate * progress)
        lift = p["knee_lift"]
        return (lift * sin**3, 3.0 * lift * rate * sin**2 * cos,
                3.0 * lift * rate**2 * sin * (2.0 * cos**2 - sin**2))

    def torques(self, x: ControlInput) -> np.ndarray:
        p = self.params
        y, dy, J, drift = self.outputs(x.q, x.v)
        w, k = p["omega"], p["k"]
        target = -w**2 * y - 2.0 * w * dy
        if p["swing"] == "placement":
            # Swing-foot placement converging at the rate k (eq. 58), critically damped: the double pole
            # at -k keeps the swing foot's start after the impact gentle (a pole at -2 omega asked
            # the hips for 250 N m there).
            target[3:5] = -(k**2) * y[3:5] - 2.0 * k * dy[3:5]
        try:  # `outputs` left the dynamics' terms at this state
            return self.dynamics.output_torques(self.robot.B, x.domain.constraints, J, target - drift)
        except np.linalg.LinAlgError as exc:
            raise ControllerError("SHS controller: singular decoupling matrix") from exc

    def reset(self) -> None:
        self.x0 = self.params["x0"]  # until the first step's kinetic energy sets it (eq. 59)

    def on_impact(self, x: ControlInput) -> None:
        """Remark 29, eq. 59: the next step's x0 from its starting kinetic energy per unit mass, which
        the rigid impact onto the landing foot gives from the pre-impact state (on the hybrid engine
        the post-impact energy itself; MuJoCo's soft impact has no single post-impact instant)."""
        p = self.params
        if p["energy_gain"]:
            v_plus, _ = self.dynamics.impact(x.q, x.v, self._landing)
            K = self.dynamics.kinetic_energy_per_kg(x.q, v_plus)
            self.x0 = p["x0"] + p["energy_gain"] * (K - p["energy_reference"])
