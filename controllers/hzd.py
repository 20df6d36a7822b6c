"""Hybrid zero dynamics: virtual constraints enforced by input-output linearization (tutorial sec. 5).

Outputs y = h0(q) - h_d(theta) - h_c(theta) (eqs. 53, 66): h0 is any differentiable function of q with
its Jacobian (`bipedsim.dynamics.kinematics`: joint angles, or e.g. the swing foot's frontal distance
from the centre of mass, sec. 5.5), h_d a Bézier polynomial of the phase variable theta (a linear
combination of joints, or a kinematic function such as the stance leg's sagittal angle, eq. 71;
`controllers.bezier`), and h_c the deadbeat
correction of Morris & Grizzle (tutorial sec. 5.3, eq. 62): at each impact it takes the post-impact
output error and its derivative and blends them to zero by `deadbeat_fraction` of the step, so the
post-impact state lies on the zero dynamics manifold and that manifold is hybrid invariant
(Theorem 15). An event-based update (Hamed & Grizzle, IEEE T-RO 2014) may then stabilise an orbit
that the outputs leave unstable: at each footstrike the end of one output's next step (e.g. the swing
hip's roll, where the foot lands) moves by a linear function of the pre-impact state's deviation from
the gait's, which vanishes on the orbit. The feedback is eq. 57-58,

    u = (L_g L_f h)^-1 (-L_f^2 h - K_p / eps^2 y - K_d / eps dy/dt),

with L_g L_f h and L_f^2 h from the Pinocchio dynamics under the active domain's constraints: with
dy/dt = J_y v and d2y/dt2 = J_y dv/dt + drift, L_f^2 h = J_y a0 + drift, where
J_y = G_h0 - h_d'(theta) G_theta and drift = drift_h0 - h_d' drift_theta - h_d'' theta_dot^2. The
torques come from one linear solve of the constrained dynamics with the outputs' rows
(`Dynamics.output_torques`), on one Pinocchio pass that the outputs' kinematics share.
"""

from __future__ import annotations

import numpy as np

from bipedsim.dynamics import Dynamics
from bipedsim.dynamics.kinematics import FUNCTIONS, Kinematics, kinematic_function
from bipedsim.errors import ControllerError, InputError
from bipedsim.schema import Field
from controllers.base import ControlInput, Controller
from controllers.bezier import Bezier


class HZDController(Controller):
    """Bézier virtual constraints with a deadbeat post-impact correction; see the module doc."""

    parameters = {
        "outputs": Field(list, item=str, doc="controlled quantities h0, in the relabeled frame (stance = left): "
                                             "joints, base coordinates (base.pitch, ...) or kinematic functions "
                                             "(bipedsim.dynamics.kinematics.FUNCTIONS)"),
        "phase": Field(dict, default={}, doc="phase variable theta = sum of coefficient x joint angle, by joint "
                                             "(or give phase_function)"),
        "phase_function": Field(str, default="", choices=("",) + tuple(FUNCTIONS),
                                doc="phase variable theta as a kinematic function instead of phase"),
        "theta_plus": Field(float, doc="phase at the start of a step, rad"),
        "theta_minus": Field(float, doc="phase at the end of a step, rad"),
        "bezier": Field(list, item=list, doc="Bézier coefficients of h_d, one list per output, rad"),
        "epsilon": Field(float, default=0.05, positive=True, doc="time scale of the output convergence, s"),
        "kp": Field(float, default=1.0, positive=True, doc="K_p of eq. 57"),
        "kd": Field(float, default=2.0, positive=True, doc="K_d of eq. 57"),
        "deadbeat_fraction": Field(float, default=0.5, minimum=0.0, maximum=1.0,
                                   doc="share of the step over which the post-impact correction fades (0: none)"),
        "event_output": Field(str, default="", doc="the output whose end of step the event-based update moves "
                                                   "(module doc; empty: no update)"),
        "event_gains": Field(dict, default={}, doc="the update's gains by section coordinate, rad per rad or rad/s"),
        "x_minus": Field(dict, default={}, doc="the gait's pre-impact state by section coordinate, the update's "
                                               "reference (bipedsim optimize writes it), rad and rad/s"),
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
        if bool(p["phase"]) == bool(p["phase_function"]):
            raise InputError("key 'controller.params.phase': give the phase variable either as joint coefficients "
                             "(phase) or as a kinematic function (phase_function), not both or neither")
        self.dynamics = Dynamics(robot)
        self.kinematics = Kinematics(robot, self.dynamics.data)  # reads the pass of `torques`' update_terms
        self._h0 = [kinematic_function(robot, name, "controller.params.outputs") for name in p["outputs"]]
        if p["phase_function"]:
            self._theta = FUNCTIONS[p["phase_function"]](robot)
        else:
            c_q, c_v = np.zeros(robot.nq), np.zeros(robot.nv)
            for joint, coefficient in p["phase"].items():
                iq, iv = robot.parameter_joint(joint, f"controller.params.phase.{joint}")
                c_q[iq], c_v[iv] = coefficient, coefficient
            self._theta = lambda k: (float(c_q @ k.q), c_v, 0.0)
        self._alpha = np.array(p["bezier"], dtype=float)
        self.bezier = Bezier(self._alpha)
        self._event = self._event_update(robot, p)
        self._span = p["theta_minus"] - p["theta_plus"]
        self._correction = np.zeros((2, len(p["outputs"])))  # post-impact (error, d error / ds)
        self.reset()

    @staticmethod
    def _event_update(robot, p) -> tuple[int, np.ndarray, np.ndarray] | None:
        """(output row, gains, reference) over the section coordinates, or None without an update."""
        if not p["event_gains"] and not p["event_output"]:
            return None
        if p["event_output"] not in p["outputs"]:
            raise InputError(f"key 'controller.params.event_output': expected one of the outputs "
                             f"({', '.join(p['outputs'])}); got {p['event_output']!r}")
        names = robot.section_names
        for key, table in (("event_gains", p["event_gains"]), ("x_minus", p["x_minus"])):
            unknown = sorted(set(table) - set(names))
            if unknown:
                raise InputError(f"key 'controller.params.{key}.{unknown[0]}': not a section coordinate of robot "
                                 f"'{robot.name}' ({', '.join(names)})")
        missing = [n for n in names if n not in p["x_minus"]]
        if missing:
            raise InputError(f"key 'controller.params.x_minus.{missing[0]}': missing; the event-based update needs "
                             "the gait's whole pre-impact state as its reference")
        gains = np.array([p["event_gains"].get(n, 0.0) for n in names])
        return p["outputs"].index(p["event_output"]), gains, np.array([p["x_minus"][n] for n in names])

    # ------------------------------------------------------------------------ outputs
    def phase_and_rate(self, q: np.ndarray, v: np.ndarray):
        """(s, theta_dot) at a relabeled state: the normalized phase and the phase rate."""
        self.kinematics.update(q, v)
        theta, gradient, _ = self._theta(self.kinematics)
        return (theta - self.params["theta_plus"]) / self._span, float(gradient @ v)

    def _desired(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """h_d + h_c and their first and second derivatives with respect to theta."""
        value, first, second = self.bezier.evaluate(s)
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

    def outputs(self, q: np.ndarray, v: np.ndarray, terms: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                                  np.ndarray]:
        """(y, dy/dt, J_y, drift) of the virtual constraints at a relabeled state: dy/dt = J_y v and
        d2y/dt2 = J_y dv/dt + drift; `terms`: the dynamics' `update_terms` ran at it."""
        k = self.kinematics
        k.update(q, v, terms)
        theta, G_theta, drift_theta = self._theta(k)
        h0 = [f(k) for f in self._h0]
        s = (theta - self.params["theta_plus"]) / self._span
        h, dh, ddh = self._desired(s)
        theta_dot = float(G_theta @ v)
        J_y = np.array([g for _, g, _ in h0]) - np.outer(dh, G_theta)
        drift = np.array([d for _, _, d in h0]) - dh * drift_theta - ddh * theta_dot**2
        return np.array([x for x, _, _ in h0]) - h, J_y @ v, J_y, drift

    # ------------------------------------------------------------------------ control
    def torques(self, x: ControlInput) -> np.ndarray:
        self.dynamics.update_terms(x.q, x.v)
        y, dy, J_y, drift = self.outputs(x.q, x.v, terms=True)
        eps, p = self.params["epsilon"], self.params
        try:
            return self.dynamics.output_torques(self.robot.B, x.domain.constraints, J_y,
                                                -drift - p["kp"] / eps**2 * y - p["kd"] / eps * dy)
        except np.linalg.LinAlgError as exc:
            raise ControllerError("HZD decoupling matrix L_g L_f h is singular") from exc

    def reset(self) -> None:
        self._correction[:] = 0.0
        self._s0 = 0.0  # s at the last impact: where the correction starts
        self.bezier = Bezier(self._alpha)

    def on_impact(self, x: ControlInput) -> None:
        """Event-based update (module doc): the next step's end of `event_output` moves by
        sum gain_i (x-_i - x_minus_i), its last two Bézier coefficients shifted alike."""
        if self._event is None:
            return
        row, gains, reference = self._event
        alpha = self._alpha.copy()
        alpha[row, -2:] += gains @ (self.robot.section_coordinates(x.q, x.v) - reference)
        self.bezier = Bezier(alpha)

    def on_footstrike(self, x: ControlInput) -> None:
        """Deadbeat correction: the post-impact output error and its phase derivative (eq. 62)."""
        self._correction[:] = 0.0
        y, dy, _, _ = self.outputs(x.q, x.v)
        self._s0, theta_dot = self.phase_and_rate(x.q, x.v)
        if self.params["deadbeat_fraction"] > 0 and abs(theta_dot) > 1e-9:
            self._correction[0], self._correction[1] = y, dy / theta_dot * self._span
