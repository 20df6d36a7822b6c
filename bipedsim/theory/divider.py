"""Gregg's hybrid reduction of the 3D compass (Gregg 2005, `../shared/papers/gregg-2005-hybrid-reduction-3d-compass.txt`).

The 3D compass-gait walker with both legs in one vertical plane (phi_ns = phi_s, sec. 2.4.4: a
rotating divider) has a Lagrangian (eq. 31) in which the plane's azimuth phi is cyclic: its momentum
c = m2(theta) phi_dot is conserved in single support (eqs. 11, 13). Routhian reduction leaves the 2D
compass with one extra, theta-dependent generalized force (eqs. 14-15):

    m a^2 (M_r theta_ddot + F_r theta_dot + g_r / a + aug / (m^2 a^4)) = 0      (eqs. 15, 34-37)

with theta = (theta_ns, theta_s) (swing, stance). The walker is rebuilt in 3D by phi_dot = c / m2(theta)
and phi = phi_0 + integral of phi_dot (eqs. 16-17); a footstrike swaps the legs, maps the rates with
Goswami's H(alpha) (eqs. 4-5, 19) and resets phi by eq. 18, phi+ = phi- - pi.

Angles as in the paper: from the vertical, one sense for both legs (the paper's x-component of the hip
is l sin(theta_s) cos(phi)); the swing foot touches a slope of angle gamma when
theta_s + theta_ns = -2 gamma (the guard of the 2D compass, which the paper keeps in 3D). State order
x = (theta_ns, theta_s, theta_dot_ns, theta_dot_s), as in eq. 4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from bipedsim.errors import SimulationError

_SWAP = np.array([1, 0])  # theta+ = P theta- (eq. 5)
_TOLERANCE = 1e-12  # solve_ivp rtol and atol


@dataclass(frozen=True)
class DividerParameters:
    """The paper's parameters (sec. 4): masses in kg, lengths in m, g in m/s^2, slope in rad, c in kg m^2/s."""

    m: float
    M: float
    a: float
    b: float
    g: float
    slope: float
    c: float

    @classmethod
    def of_paper_search(cls, c: float = 0.01) -> DividerParameters:
        """gamma = 4 deg, mu = M/m = 2, beta = b/a = 1, a = 0.5, g = 9.8, m = 89 (sec. 4, Fig. 6)."""
        return cls(m=89.0, M=178.0, a=0.5, b=0.5, g=9.8, slope=math.radians(4.0), c=c)

    @property
    def beta(self) -> float:
        return self.b / self.a

    @property
    def mu(self) -> float:
        return self.M / self.m

    @property
    def stance_inertia(self) -> float:
        """1 + (1 + beta)^2 (1 + mu): the stance leg's normalized inertia about the foot (eq. 34)."""
        return 1.0 + (1.0 + self.beta) ** 2 * (1.0 + self.mu)


class ReducedDivider:
    """The reduced 2D hybrid model and its 3D reconstruction (see the module doc)."""

    def __init__(self, params: DividerParameters):
        self.params = params

    # ------------------------------------------------------------------ continuous phase
    def normalized_m2(self, theta: np.ndarray) -> float:
        """m2(theta) / (m a^2): the walker's normalized inertia about the vertical through the stance
        foot (eq. 13; the square root of eq. 37's denominator)."""
        beta, K = self.params.beta, self.params.stance_inertia
        s_ns, s_s = math.sin(theta[0]), math.sin(theta[1])
        return beta**2 * s_ns**2 - 2.0 * beta * (1.0 + beta) * s_ns * s_s + K * s_s**2

    def m2(self, theta: np.ndarray) -> float:
        """m2(theta), kg m^2 (eq. 13)."""
        p = self.params
        return p.m * p.a**2 * self.normalized_m2(theta)

    def acceleration(self, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray:
        """theta_ddot of the reduced model, eq. 15 with eqs. 34-37."""
        p, beta, K = self.params, self.params.beta, self.params.stance_inertia
        th_ns, th_s = theta
        coupling = beta * (1.0 + beta)
        M_r = np.array([[beta**2, -coupling * math.cos(th_ns - th_s)],
                        [-coupling * math.cos(th_ns - th_s), K]])
        sine = coupling * math.sin(th_ns - th_s)
        F_r_theta_dot = np.array([-sine * theta_dot[1] ** 2, sine * theta_dot[0] ** 2])
        g_r = np.array([p.g * beta * math.sin(th_ns), -p.g * (1.0 + (1.0 + beta) * (1.0 + p.mu)) * math.sin(th_s)])
        denominator = self.normalized_m2(theta) ** 2
        aug = p.c**2 / denominator * np.array([
            beta * math.cos(th_ns) * (-beta * math.sin(th_ns) + (1.0 + beta) * math.sin(th_s)),
            math.cos(th_s) * (coupling * math.sin(th_ns) - K * math.sin(th_s)),
        ])
        return -np.linalg.solve(M_r, F_r_theta_dot + g_r / p.a + aug / (p.m**2 * p.a**4))

    def phi_rate(self, theta: np.ndarray) -> float:
        """phi_dot = c / m2(theta), rad/s (eq. 16)."""
        return self.params.c / self.m2(theta)

    def flow(self, t: float, y: np.ndarray) -> np.ndarray:
        """d/dt of y = (theta_ns, theta_s, theta_dot_ns, theta_dot_s, phi): eqs. 15-17."""
        theta, theta_dot = y[:2], y[2:4]
        return np.concatenate([theta_dot, self.acceleration(theta, theta_dot), [self.phi_rate(theta)]])

    def guard(self, t: float, y: np.ndarray) -> float:
        """theta_s + theta_ns + 2 gamma: with the swing foot ahead, its height above the slope has this
        sign; zero when the foot is on the slope."""
        return y[0] + y[1] + 2.0 * self.params.slope

    @staticmethod
    def swing_ahead(t: float, y: np.ndarray) -> float:
        """theta_ns - theta_s: positive once the swing foot has passed the stance foot."""
        return y[0] - y[1]

    # ------------------------------------------------------------------ footstrike
    def impact(self, x_minus: np.ndarray, phi_minus: float) -> tuple[np.ndarray, float]:
        """The reset: theta+ = P theta-, theta_dot+ = H(alpha) theta_dot- (eqs. 4-5, 19), phi+ = phi- - pi
        (eq. 18); phi_dot+ = c / m2(theta+) follows (eq. 43)."""
        beta, mu = self.params.beta, self.params.mu
        cos_2alpha = math.cos(x_minus[1] - x_minus[0])  # theta_s - theta_ns = 2 alpha (eq. 3)
        Q_minus = np.array([[-beta, -beta + (mu * (1 + beta) ** 2 + 2 * (1 + beta)) * cos_2alpha],
                            [0.0, -beta]])
        Q_plus = np.array([[beta * (beta - (1 + beta) * cos_2alpha),
                            (1 + beta) * ((1 + beta) - beta * cos_2alpha) + 1 + mu * (1 + beta) ** 2],
                           [beta**2, -beta * (1 + beta) * cos_2alpha]])
        rates = np.linalg.solve(Q_plus, Q_minus @ x_minus[2:])
        return np.concatenate([x_minus[:2][_SWAP], rates]), phi_minus - math.pi

    # ------------------------------------------------------------------ steps
    def step(self, x_plus: np.ndarray, phi_plus: float = 0.0, t_max: float = 3.0):
        """Flow from a post-impact state to the next footstrike: the swing foot passes the stance foot
        (where a straight leg dips below the ground, which the paper ignores), then reaches the slope
        moving down.

        Returns:
            (x_minus, phi_minus, duration).

        Raises:
            SimulationError: no footstrike within t_max (the walker fell back or stalled).
        """
        y, t = np.concatenate([x_plus, [phi_plus]]), 0.0
        for event in (_terminal(self.swing_ahead, 1.0), _terminal(self.guard, -1.0)):
            sol = solve_ivp(self.flow, (t, t_max), y, method="DOP853", rtol=_TOLERANCE, atol=_TOLERANCE,
                            events=event)
            if not sol.t_events[0].size:
                raise SimulationError(f"reduced divider: no footstrike within {t_max:g} s of "
                                      f"{np.round(x_plus, 5).tolist()}")
            y, t = sol.y_events[0][0], float(sol.t_events[0][0])
        return y[:4], float(y[4]), t

    def return_map(self, x_plus: np.ndarray) -> np.ndarray:
        """Post-impact state to the next post-impact state (the paper's section, sec. 4). phi does not
        enter it: with c fixed the reduced model is autonomous in theta."""
        x_minus, phi_minus, _ = self.step(x_plus)
        return self.impact(x_minus, phi_minus)[0]


def _terminal(function, direction: float):
    """A solve_ivp event that stops the integration at a crossing of `function` in `direction`."""
    def event(t, y):
        return function(t, y)
    event.terminal, event.direction = True, direction
    return event
