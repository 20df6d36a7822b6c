"""Symmetric hybrid systems (Razavi, Bloch, Chevallereau & Grizzle 2017,
`../shared/papers/razavi-2017-symmetry-in-legged-locomotion.txt`, secs. 2-4).

A second-order hybrid system in coordinates q = (phi, psi) (m odd and n even coordinates) whose every
step starts at the same configuration q+ = (-phi_0, psi_0) (eq. 7). It is a symmetric hybrid system
(SHS) when its vector field is odd in phi and even in psi (eqs. 8-9: the odd-even test of Definition 4,
`odd_even_residual`) and its impact keeps phi_dot and reverses psi_dot (eq. 10); then every synchronized
solution is periodic (Corollary 12) and the restricted Poincare map, step-start velocities to the next
step's, has an eigenvalue 1 (Proposition 14). Asymmetries (a pushing force, a slope, impact loss) make
it a perturbed SHS (PSHS, Definition 22) with isolated, stable limit cycles (Proposition 24, Example 26).

Here: the hybrid systems of the paper's examples (3D LIP, 3D IP, system 16, 2D LIP with a force, the
pendulum on a slope, the 3D LIP with a force), their restricted Poincare maps integrated numerically,
and the closed forms they are checked against (eqs. 19-20, 23, 26, 37-38, 43).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from bipedsim.analysis.poincare import find_fixed_point, jacobian, sorted_eigenvalues
from bipedsim.errors import SimulationError
from bipedsim.numerics import newton
from controllers.base import ControlInput
from controllers.shs import SHSController

_TOLERANCE = 1e-12  # solve_ivp rtol and atol
_JACOBIAN_STEP = 1e-6

Acceleration = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (q, q_dot) -> q_ddot


@dataclass(frozen=True)
class StepStartHybridSystem:
    """A second-order hybrid system whose steps all start at the configuration `start` (eq. 7).

    Attributes:
        acceleration: q_ddot = X(q, q_dot) in the continuous phase (eq. 11).
        start: q+, the configuration at the beginning of every step.
        guard: h(q), zero on the switching surface; the step ends where h crosses zero upward.
        impact: q_dot+ as a function of q_dot- (the velocity part of the reset).
        odd: how many leading coordinates are odd (phi); the others are even (psi).
        tolerance: solve_ivp's rtol and atol.
    """

    acceleration: Acceleration
    start: np.ndarray
    guard: Callable[[np.ndarray], float]
    impact: Callable[[np.ndarray], np.ndarray]
    odd: int
    tolerance: float = _TOLERANCE

    def flow(self, t: float, y: np.ndarray) -> np.ndarray:
        k = len(self.start)
        return np.concatenate([y[k:], self.acceleration(y[:k], y[k:])])

    def _solve(self, q_dot: np.ndarray, t_max: float, dense_output: bool = False):
        """solve_ivp from (start, q_dot) to the switching surface."""
        k = len(self.start)

        def reach(t, y):
            return self.guard(y[:k])
        reach.terminal, reach.direction = True, 1.0
        sol = solve_ivp(self.flow, (0.0, t_max), np.concatenate([self.start, q_dot]), method="DOP853",
                        rtol=self.tolerance, atol=self.tolerance, events=reach, dense_output=dense_output)
        if not sol.t_events[0].size:
            raise SimulationError(f"no impact within {t_max:g} s from step-start velocity {np.round(q_dot, 6).tolist()}")
        return sol

    def step(self, q_dot: np.ndarray, t_max: float = 10.0) -> tuple[float, np.ndarray, np.ndarray]:
        """From (start, q_dot) to the switching surface: (duration, q-, q_dot-).

        Raises:
            SimulationError: the surface is not reached within t_max.
        """
        k = len(self.start)
        sol = self._solve(q_dot, t_max)
        y = sol.y_events[0][0]
        return float(sol.t_events[0][0]), y[:k], y[k:]

    def path(self, q_dot: np.ndarray, samples: int, t_max: float = 10.0) -> np.ndarray:
        """The states (q, q_dot) at `samples` evenly spaced times of the step from (start, q_dot)."""
        sol = self._solve(q_dot, t_max, dense_output=True)
        return sol.sol(np.linspace(0.0, sol.t_events[0][0], samples)).T

    def poincare_map(self, q_dot: np.ndarray) -> np.ndarray:
        """The restricted Poincare map: step-start velocities to those of the next step."""
        return self.impact(self.step(q_dot)[2])

    def mid_step_rate(self, q_dot: np.ndarray, t_max: float = 10.0) -> float:
        """psi_dot where phi first reaches 0, for a (1, 1)-dimensional system: zero exactly when the step
        from (start, q_dot) is synchronized (Definition 7). For the 3D LIP it has the sign of -L
        (eq. 23); in general it is a synchronization measure computed by integration (Proposition 32)."""
        def mid_step(t, y):
            return y[0]
        mid_step.terminal, mid_step.direction = True, 1.0
        sol = solve_ivp(self.flow, (0.0, t_max), np.concatenate([self.start, q_dot]), method="DOP853",
                        rtol=self.tolerance, atol=self.tolerance, events=mid_step)
        if not sol.t_events[0].size:
            raise SimulationError(f"phi does not reach 0 within {t_max:g} s from {np.round(q_dot, 6).tolist()}")
        return float(sol.y_events[0][0][3])

    def synchronized_velocity(self, phi_dot: float, psi_dot_bracket: tuple[float, float]) -> np.ndarray:
        """The step-start velocity (phi_dot, psi_dot) with psi_dot in the bracket whose step is
        synchronized (a root of `mid_step_rate`): by Corollary 12, a periodic orbit."""
        psi_dot = brentq(lambda w: self.mid_step_rate(np.array([phi_dot, w])), *psi_dot_bracket, xtol=1e-14)
        return np.array([phi_dot, psi_dot])


def odd_even_residual(acceleration: Acceleration, odd: int, states: np.ndarray) -> float:
    """Definition 4's symmetry test, eqs. 8-9, at the given states (rows (q, q_dot)): the largest
    |f(-phi, psi, phi_dot, -psi_dot) + f(phi, psi, phi_dot, psi_dot)| and |g(...) - g(...)|. Zero for a
    symmetric vector field."""
    k = states.shape[1] // 2
    flip = np.ones(k)
    flip[:odd] = -1.0
    worst = 0.0
    for state in states:
        q, q_dot = state[:k], state[k:]
        a, b = acceleration(q, q_dot), acceleration(flip * q, -flip * q_dot)
        worst = max(worst, float(np.abs(b - flip * a).max()))
    return worst


def circle_guard(x0: float, y0: float) -> Callable[[np.ndarray], float]:
    """x^2 + y^2 - (x0^2 + y0^2): the switching surface of equal stance and swing legs (eqs. 29, 46)."""
    r2 = x0**2 + y0**2
    return lambda q: float(q[0] ** 2 + q[1] ** 2 - r2)


# ---------------------------------------------------------------------------------------- examples
def lip3d(omega2: float, x0: float, y0: float, force: float = 0.0, c1: float = 1.0, c2: float = 1.0) -> StepStartHybridSystem:
    """The (x0, y0)-invariant 3D LIP (Example 13; eqs. 17, 5) in the alternating frame, with the
    asymmetries of Example 26: a force `force` per unit mass along x (eq. 44) and the impact
    x_dot+ = c1 x_dot-, y_dot+ = -c2 y_dot- (eq. 45). An SHS for force = 0, c1 = c2 = 1."""
    return StepStartHybridSystem(
        acceleration=lambda q, q_dot: omega2 * q + np.array([force, 0.0]),
        start=np.array([-x0, y0]), guard=circle_guard(x0, y0),
        impact=lambda v: np.array([c1 * v[0], -c2 * v[1]]), odd=1)


def ip3d(g: float, length: float, x0: float, y0: float) -> StepStartHybridSystem:
    """The 3D inverted pendulum with a massless leg (Example 10) and its SHS ally's impact (eq. 15)."""
    def acceleration(q, q_dot):
        z = math.sqrt(length**2 - q @ q)
        z_dot = -(q @ q_dot) / z
        kinetic = 0.5 * (q_dot @ q_dot + z_dot**2)
        return (g * z - 2.0 * kinetic) / length**2 * q
    return StepStartHybridSystem(acceleration, np.array([-x0, y0]), circle_guard(x0, y0),
                                 lambda v: np.array([v[0], -v[1]]), odd=1)


def system16(x0: float, y0: float) -> StepStartHybridSystem:
    """The abstract SHS of Example 11, eq. 16, with the 3D LIP's impact."""
    def acceleration(q, q_dot):
        x, y = q
        x_dot, y_dot = q_dot
        K = x_dot**2 + y_dot**2
        return np.array([10 * x + (math.tan(x) - math.sin(x)) * K + x * math.exp(y) + x * math.exp(x_dot) + y * y_dot,
                         10 * y**2 + math.exp(x**2) + x * y_dot])
    return StepStartHybridSystem(acceleration, np.array([-x0, y0]), circle_guard(x0, y0),
                                 lambda v: np.array([v[0], -v[1]]), odd=1)


def planar(odd_part: Callable[[float], float], push: Callable[[float], float], c1: float, c2: float,
           x0: float) -> StepStartHybridSystem:
    """The planar PSHS of Proposition 24: x_ddot = f_s(x) + c1 F(x), x+ = -x0, x_dot+ = c2 x_dot-,
    switching at x = x0 ((1, 0)-dimensional)."""
    return StepStartHybridSystem(
        acceleration=lambda q, q_dot: np.array([odd_part(q[0]) + c1 * push(q[0])]),
        start=np.array([-x0]), guard=lambda q: float(q[0] - x0), impact=lambda v: c2 * v, odd=1)


def lip2d_with_force(omega2: float, x0: float, c1: float, c2: float, force: Callable[[float], float]) -> StepStartHybridSystem:
    """Example 23: the 2D LIP pushed by c1 F0(x) (per unit mass, eq. 30), impact loss c2 (eq. 31)."""
    return planar(lambda x: omega2 * x, force, c1, c2, x0)


def pendulum_on_slope(omega2: float, slope: float, theta0: float) -> StepStartHybridSystem:
    """Example 25: the inverted pendulum biped on a slope (eq. 40), theta+ = -theta0 and the impact
    theta_dot+ = cos(2 theta0) theta_dot- (eqs. 39, 41)."""
    return planar(lambda th: omega2 * math.cos(slope) * math.sin(th), math.cos, omega2 * math.sin(slope),
                  math.cos(2 * theta0), theta0)


# ------------------------------------------------------------------------------------ closed forms
def lip3d_solution(t: float, omega2: float, x0: float, y0: float, x_dot0: float, y_dot0: float) -> np.ndarray:
    """(x, y)(t) of the 3D LIP from (-x0, y0) with velocities (x_dot0, y_dot0): eqs. 19-20."""
    w = math.sqrt(omega2)
    return np.array([-x0 * math.cosh(w * t) + x_dot0 / w * math.sinh(w * t),
                     y0 * math.cosh(w * t) + y_dot0 / w * math.sinh(w * t)])


def synchronization_measure(q_dot: np.ndarray, omega2: float, x0: float, y0: float) -> float:
    """L = x_dot y_dot + omega^2 x0 y0 (eq. 23): zero exactly for synchronized steps of the 3D LIP."""
    return float(q_dot[0] * q_dot[1] + omega2 * x0 * y0)


def kinetic_energy(q_dot: np.ndarray) -> float:
    """K = (x_dot^2 + y_dot^2) / 2 (per unit mass)."""
    return 0.5 * float(q_dot @ q_dot)


def synchronized_velocity(K: float, omega2: float, x0: float, y0: float) -> np.ndarray:
    """The step-start velocity (x_dot > 0, y_dot < 0) of the 3D LIP with kinetic energy K and L = 0."""
    p = omega2 * x0 * y0  # x_dot * (-y_dot)
    if K < p:
        raise ValueError(f"no synchronized step with K = {K:g} < omega^2 x0 y0 = {p:g}")
    s, d = math.sqrt(2 * K + 2 * p), math.sqrt(2 * K - 2 * p)  # x_dot - y_dot, x_dot + y_dot
    return np.array([(s + d) / 2, (d - s) / 2])


def lip3d_eigenvalue(K0: float, omega2: float, x0: float, y0: float) -> float:
    """lambda of Proposition 16, eq. 26: the synchronization eigenvalue of the 3D LIP's periodic orbit
    with step-start kinetic energy K0 (the other eigenvalue is 1)."""
    a = omega2 * (y0**2 - x0**2)
    return -1.0 + 2.0 * a / (a + 2.0 * math.sqrt(K0**2 - omega2**2 * x0**2 * y0**2))


def planar_fixed_point(c1: float, c2: float, W0: float) -> tuple[float, float]:
    """(K*, lambda) of Proposition 24 (eqs. 37-38): K* = c2^2 c1 W0 / (1 - c2^2), lambda = c2^2."""
    return c2**2 * c1 * W0 / (1.0 - c2**2), c2**2


def slope_fixed_point(omega2: float, slope: float, theta0: float) -> tuple[float, float]:
    """(K*, lambda) of Example 25, eq. 43, with W0 of eq. 42."""
    c2 = math.cos(2 * theta0)
    return 2 * omega2 * c2**2 * math.sin(theta0) * math.sin(slope) / (1 - c2**2), c2**2


# --------------------------------------------------------------------------------------- analysis
@dataclass(frozen=True)
class LimitCycle:
    """A fixed point of a restricted Poincare map and its eigenvalues (largest magnitude first)."""

    q_dot: np.ndarray
    eigenvalues: np.ndarray
    duration: float


def limit_cycle(system: StepStartHybridSystem, q_dot_guess: np.ndarray) -> LimitCycle:
    """The PSHS's isolated limit cycle near the guess (Newton on the restricted Poincare map)."""
    fp = find_fixed_point(system.poincare_map, q_dot_guess, tol=1e-11, step=_JACOBIAN_STEP)
    return LimitCycle(fp.x, fp.eigenvalues, system.step(fp.x)[0])


def periodic_orbit_eigenvalues(system: StepStartHybridSystem, q_dot: np.ndarray) -> np.ndarray:
    """Eigenvalues of the restricted Poincare map's Jacobian at q_dot (a fixed point of an SHS, one of
    a family: Proposition 14 says one eigenvalue is 1)."""
    return sorted_eigenvalues(jacobian(system.poincare_map, q_dot, _JACOBIAN_STEP))


TABLE1 = ((1, 0.5, 0.95, 0.92), (2, 1.0, 0.90, 0.90), (3, 2.0, 0.90, 0.85))
"""Example 26's cases: (case, F0, c1, c2) (Table 1)."""
TABLE2 = {1: (0.078, 2.680, 0.905, 1.0, -0.705, -0.772), 2: (0.117, 2.522, 0.810, 1.0, -0.680, -0.757),
          3: (0.145, 5.037, 0.811, 1.0, -0.750, -0.880)}
"""The paper's Table 2: case -> (L*, K*, lambda1, lambda1_s, lambda2, lambda2_s)."""


def lip3d_force_table(omega2: float = 9.0, x0: float = 0.3, y0: float = 0.4) -> list[dict]:
    """Example 26 / Table 2: for each case of Table 1 the PSHS limit cycle (L*, K*), its eigenvalues
    (lambda1 nearest 1, lambda2) and the SHS's at the same K* (1 and eq. 26's lambda, from the
    numerical map of the unperturbed 3D LIP on the synchronized orbit with that energy)."""
    rows = []
    shs = lip3d(omega2, x0, y0)
    for case, force, c1, c2 in TABLE1:
        guess = synchronized_velocity(TABLE2[case][1], omega2, x0, y0)
        cycle = limit_cycle(lip3d(omega2, x0, y0, force, c1, c2), guess)
        K = kinetic_energy(cycle.q_dot)
        shs_eigenvalues = periodic_orbit_eigenvalues(shs, synchronized_velocity(K, omega2, x0, y0))
        rows.append({
            "case": case, "L": synchronization_measure(cycle.q_dot, omega2, x0, y0), "K": K,
            "lambda1": _real(cycle.eigenvalues[0]), "lambda2": _real(cycle.eigenvalues[1]),
            "lambda1_shs": _real(shs_eigenvalues[0]), "lambda2_shs": _real(shs_eigenvalues[1]),
        })
    return rows


def _real(w: complex) -> float:
    """An eigenvalue that must be real (2 x 2 maps with real spectra here)."""
    if abs(np.imag(w)) > 1e-9:
        raise SimulationError(f"expected a real eigenvalue, got {w}")
    return float(np.real(w))


# ------------------------------------------------------------------------- a robot's zero dynamics
class HipZeroDynamics:
    """The zero dynamics of a biped whose SHS controller (controllers/shs.py, swing = 'scissor') holds
    its outputs at zero, in the hip's coordinates (x, y) relative to the stance foot (Example 19;
    equivalent to (q1, q2) by Proposition 6): x forward, y from the hip out to the stance foot (the
    paper's alternating frame). `acceleration` is its vector field (x_ddot, y_ddot), obtained from the
    full model in single support (the robot's first domain): the state on the zero dynamics manifold
    is rebuilt (stance leg by inverse kinematics, swing leg mirrored, torso and knees at their
    targets) and the controller's torques applied. The robot's roles (torso_pitch, each leg's hip_roll
    and hip_pitch) say which section coordinates these are."""

    def __init__(self, robot, controller):
        self.robot, self.controller = robot, controller
        self.domain = robot.first_domain
        self._n = len(robot.section)
        section = lambda role, leg=None: robot.section_index(robot.role(role, "the SHS zero dynamics", leg))
        self._torso_pitch = section("torso_pitch")
        self._stance = [section("hip_roll", "left"), section("hip_pitch", "left")]
        self._swing = [section("hip_roll", "right"), section("hip_pitch", "right")]
        self._hip = controller.hip_point
        self._stance_foot = robot.legs["left"].frame_id

    def _section(self, stance: np.ndarray, stance_rates: np.ndarray) -> np.ndarray:
        """Section coordinates on the manifold from the stance leg's (roll, pitch) and their rates."""
        n, pitch = self._n, self.controller.params["pitch"]
        x = np.zeros(2 * n)
        x[self._torso_pitch] = pitch
        x[self._stance] = stance
        x[self._swing] = -stance[0], -stance[1] - 2 * pitch
        x[[n + i for i in self._stance]] = stance_rates
        x[[n + i for i in self._swing]] = -stance_rates[0], -stance_rates[1]
        return x

    def _full_state(self, stance: np.ndarray, stance_rates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.controller.dynamics.section_state(self._section(stance, stance_rates), self.domain.constraints)

    def _hip_state(self, q_full, v_full) -> tuple[np.ndarray, np.ndarray]:
        dynamics = self.controller.dynamics
        offset = dynamics.frame_position(q_full, self.robot.hip_frame_id) - dynamics.frame_position(q_full, self._stance_foot)
        velocity = dynamics.frame_velocity(q_full, v_full, self.robot.hip_frame_id)
        return np.array([offset[0], -offset[1]]), np.array([velocity[0], -velocity[1]])

    def state(self, q: np.ndarray, q_dot: np.ndarray):
        """The full relabeled state (q, v) on the manifold with hip coordinates q and rates q_dot."""
        stance = newton(lambda angles: self._hip_state(*self._full_state(angles, np.zeros(2)))[0] - q, np.zeros(2),
                        tol=1e-12, forward=True, error=SimulationError,
                        what=f"the SHS zero dynamics' stance leg for hip coordinates {np.round(q, 6).tolist()}").x
        rates = np.linalg.solve(np.column_stack([self._hip_state(*self._full_state(stance, e))[1] for e in np.eye(2)]),
                                q_dot)
        return self._full_state(stance, rates)

    def acceleration(self, q: np.ndarray, q_dot: np.ndarray) -> np.ndarray:
        """(x_ddot, y_ddot) of the zero dynamics at hip coordinates q and rates q_dot."""
        q_full, v_full = self.state(q, q_dot)
        controller, dynamics = self.controller, self.controller.dynamics
        u = controller.torques(ControlInput(0.0, q_full, v_full, "left", 0, 0.0, self.domain))
        a, _ = dynamics.constrained_acceleration(q_full, v_full, self.robot.B @ u, self.domain.constraints)
        J, drift = dynamics.jacobian_and_drift(q_full, v_full, (self._hip,))
        hip = J @ a + drift
        return np.array([hip[0], -hip[1]])


def scissor_zero_dynamics(robot, x0: float, y0: float, pitch: float, c1: float = 1.0,
                          c2: float = 1.0) -> tuple[StepStartHybridSystem, HipZeroDynamics]:
    """The robot's zero dynamics under the SHS controller with scissor symmetry (Example 19), torso
    leaning `pitch`, as a step-start hybrid system in hip coordinates: steps from (-x0, y0) to the
    circle of eq. 29 with Example 27's impact (x_dot+, y_dot+) = (c1 x_dot-, -c2 y_dot-). An SHS for
    pitch = 0 and c1 = c2 = 1 (Proposition 20). Returns the system and its vector field's source."""
    controller = SHSController(robot, {"x0": x0, "y0": y0, "pitch": pitch, "swing": "scissor"})
    dynamics = HipZeroDynamics(robot, controller)
    system = StepStartHybridSystem(dynamics.acceleration, np.array([-x0, y0]), circle_guard(x0, y0),
                                   lambda v: np.array([c1 * v[0], -c2 * v[1]]), odd=1, tolerance=1e-9)
    return system, dynamics
