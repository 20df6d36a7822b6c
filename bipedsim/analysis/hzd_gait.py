"""Periodic HZD gaits: Bézier virtual constraints built from a gait's pre-impact state, so that the
zero dynamics manifold is hybrid invariant by construction (tutorial sec. 5.3-5.4; Westervelt et al.
2007, ch. 6).

A symmetric period-one gait under virtual constraints y = h0(q) - h_d(theta) of degree M is fixed by
its pre-impact state x- on the section and, for M > 3, the interior Bézier coefficients. With x+ the
relabeled post-impact state (the rigid impact map Delta) the end coefficients are

    alpha_M = h0(q-),   alpha_{M-1} = alpha_M - (dh0/dt / dtheta/dt)(x-) (theta- - theta+) / M,
    alpha_0 = h0(q+),   alpha_1     = alpha_0 + (dh0/dt / dtheta/dt)(x+) (theta- - theta+) / M,

so that y and dy/dt vanish at both ends of the step: x- and x+ lie on the zero dynamics manifold Z,
and Delta(S n Z) is in Z at the gait. The gait is periodic when the zero dynamics carries x+ back to
x- (`GaitStep.periodicity`).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from bipedsim.analysis.zero_dynamics import RestrictedMap
from bipedsim.dynamics.kinematics import FUNCTIONS, Kinematics, kinematic_function
from bipedsim.engines.hybrid import HybridModel, HybridStep
from bipedsim.errors import BipedsimError, FixedPointError, InputError
from bipedsim.numerics import broyden_update, central_difference_jacobian, forked_map
from controllers.bezier import Bezier
from controllers.hzd import HZDController


@dataclass
class Boundary:
    """h0, its rate, theta and its rate at one relabeled state."""

    h0: np.ndarray
    h0_rate: np.ndarray
    theta: float
    theta_rate: float


class GaitBuilder:
    """Builds HZD controller parameters from a pre-impact state, for one robot, model and outputs.

    Args:
        model: the hybrid model (its section is the footstrike; its controller is replaced per gait).
        outputs: h0, as the HZD controller's `outputs` (joints or kinematic functions).
        phase_function: theta, a kinematic function (`bipedsim.dynamics.kinematics.FUNCTIONS`).
        degree: Bézier degree M (at least 3).
        settings: the HZD controller's other parameters (epsilon, kp, kd, deadbeat_fraction).
    """

    def __init__(self, model: HybridModel, outputs: list[str], phase_function: str, degree: int = 3,
                 settings: dict[str, Any] | None = None):
        if degree < 3:
            raise InputError(f"Bézier degree {degree}: a gait built from its boundary states needs degree 3 or more")
        self.model, self.robot = model, model.robot
        self.outputs, self.phase_function, self.degree = list(outputs), phase_function, degree
        self.settings = dict(settings or {})
        self._kinematics = Kinematics(self.robot)
        self._h0 = [kinematic_function(self.robot, name, "outputs") for name in outputs]
        self._theta = FUNCTIONS[phase_function](self.robot)

    def boundary(self, q: np.ndarray, v: np.ndarray) -> Boundary:
        k = self._kinematics
        k.update(q, v)
        values = [f(k) for f in self._h0]
        theta, gradient, _ = self._theta(k)
        return Boundary(np.array([x for x, _, _ in values]), np.array([g @ v for _, g, _ in values]),
                        theta, float(gradient @ v))

    def post_impact(self, x_minus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q-, v-, q+, v+): the pre-impact state of section coordinates x- and the relabeled state
        after the rigid footstrike (no controller hook: the impact map alone)."""
        model, robot = self.model, self.robot
        q, v = model.state(x_minus)
        v_plus, _ = model.dynamics.impact(q, v, model.section.impact)
        return q, v, robot.mirror.q(q), robot.mirror.v(v_plus)

    def params(self, x_minus: np.ndarray, interior: np.ndarray | None = None) -> dict[str, Any]:
        """HZD controller parameters of the gait through x- (module doc), x- among them (the reference of
        an event-based update); `interior`: the coefficients alpha_2 .. alpha_{M-2}, (outputs, M - 3),
        for M > 3."""
        q, v, q_plus, v_plus = self.post_impact(x_minus)
        end, start = self.boundary(q, v), self.boundary(q_plus, v_plus)
        span, M = end.theta - start.theta, self.degree
        alpha = np.zeros((len(self.outputs), M + 1))
        alpha[:, 0], alpha[:, M] = start.h0, end.h0
        alpha[:, 1] = start.h0 + start.h0_rate / start.theta_rate * span / M
        alpha[:, M - 1] = end.h0 - end.h0_rate / end.theta_rate * span / M
        if M > 3:
            alpha[:, 2:M - 1] = np.asarray(interior).reshape(len(self.outputs), M - 3)
        return {**self.settings, "outputs": self.outputs, "phase_function": self.phase_function,
                "theta_plus": start.theta, "theta_minus": end.theta, "bezier": alpha.tolist(),
                "x_minus": dict(zip(self.robot.section_names, map(float, x_minus)))}

    def controller(self, x_minus: np.ndarray, interior: np.ndarray | None = None) -> HZDController:
        return HZDController(self.robot, self.params(x_minus, interior))


@dataclass
class GaitStep:
    """One step of a candidate gait on the hybrid model, from x+ to the next footstrike."""

    x_minus: np.ndarray
    x_next: np.ndarray
    step: HybridStep
    torque_integral: float
    """Integral of |u|^2 over the step, N^2 m^2 s."""
    peak_torque: float
    theta_rate_min: float
    """Smallest d theta / dt over the step: positive when theta is monotonic."""
    end_phase: float
    """The normalized phase s where the step met the guard: 1 on a periodic gait (the guard has other
    roots: without this the zero dynamics' coordinates can repeat at a state that does not)."""

    @property
    def periodicity(self) -> np.ndarray:
        return self.x_next - self.x_minus


def walk_gait_step(builder: GaitBuilder, x_minus: np.ndarray, interior: np.ndarray | None = None) -> GaitStep:
    """Integrate one step of the gait through x- under its own HZD controller on the builder's model
    (the model's controller is set to it), with the torques and the phase rate along the step.

    Raises:
        Fall: the step fell or stalled.
    """
    model, robot = builder.model, builder.robot
    controller = builder.controller(x_minus, interior)
    model.controller = controller
    _, _, q_plus, v_plus = builder.post_impact(x_minus)
    step = model.step(q_plus, v_plus)
    torques, rates, times = [], [], []
    for domain_name, ts, states in step.flows:
        domain = model.domains[domain_name]
        for t, y in zip(ts, states):
            q, v = y[:robot.nq], y[robot.nq:]
            torques.append(model.torques(domain, t, q, v))
            rates.append(controller.phase_and_rate(q, v)[1])
            times.append(t)
    u2 = np.array([u @ u for u in torques])
    integral = float(np.trapezoid(u2, times)) if len(times) > 1 else 0.0
    x_next = robot.section_coordinates(step.q_minus, step.v_minus)
    return GaitStep(np.asarray(x_minus, float), x_next, step, integral, float(np.sqrt(u2.max())), float(min(rates)),
                    controller.phase_and_rate(step.q_minus, step.v_minus)[0])


def refit_output(robot, params: dict[str, Any], step: HybridStep, old: str, new: str) -> dict[str, Any]:
    """HZD parameters with output `old` replaced by the kinematic function `new`, its Bézier fitted
    along a step of the gait (the step's states, the ends' values and slopes kept, least squares in
    between): the same gait under other outputs, e.g. the paper's fix (sec. 5.5), the swing foot's
    frontal distance from the centre of mass for the swing hip's roll."""
    kinematics, f = Kinematics(robot), kinematic_function(robot, new, "outputs")
    if params.get("phase_function") not in FUNCTIONS:
        raise InputError("refit_output: the gait's phase must be a kinematic function (phase_function)")
    theta = FUNCTIONS[params["phase_function"]](robot)
    span = params["theta_minus"] - params["theta_plus"]
    s, values, slopes = [], [], []
    for _, _, states in step.flows:
        for y in states:
            kinematics.update(y[:robot.nq], y[robot.nq:])
            (th, g_th, _), (value, g_f, _) = theta(kinematics), f(kinematics)
            v = y[robot.nq:]
            s.append((th - params["theta_plus"]) / span)
            values.append(value)
            slopes.append((g_f @ v) / (g_th @ v) * span)
    degree = len(params["bezier"][0]) - 1
    fit = Bezier.fit(np.array(s), np.array(values), degree, end_slopes=(slopes[0], slopes[-1]))
    outputs, bezier = list(params["outputs"]), [list(b) for b in params["bezier"]]
    if old not in outputs:
        raise InputError(f"refit_output: '{old}' is not one of the gait's outputs ({', '.join(outputs)})")
    row = outputs.index(old)
    outputs[row], bezier[row] = new, fit.alpha[0].tolist()
    return {**params, "outputs": outputs, "bezier": bezier}


def margin_scale(name: str, weight: float) -> float:
    """The scale that makes an admissibility margin (its name says its kind) comparable with the others
    as a constraint: forces by the robot's weight (N), impulses by the weight times 0.1 s, lift-off
    speeds by 1 m/s, clearances by 1 cm."""
    for kind, scale in (("force", weight), ("impulse", 0.1 * weight), ("speed", 1.0), ("clearance", 0.01)):
        if kind in name:
            return scale
    return 1.0


@dataclass(frozen=True)
class GaitProblem:
    """What a gait must satisfy (tutorial sec. 5.4): a target speed, torque bounds, a swing-foot
    clearance (above the engine's own check), theta strictly increasing."""

    target_speed: float
    torque_limit: float
    min_clearance: float = 0.0
    min_theta_rate: float = 0.05
    max_eigenvalue: float | None = None
    """Bound on the restricted Poincaré map's spectral radius (`GaitOptimizer.restricted_eigenvalues`),
    or None for none."""


@dataclass
class OptimizedGait:
    """The optimiser's result: the decision vector, its gait step, the constraint margins, how it ran."""

    z: np.ndarray
    gait: GaitStep
    margins: dict[str, float]
    cost: float
    iterations: int
    evaluations: int
    success: bool
    """Admissible: every equality within 1e-6, every inequality above -1e-6."""
    message: str


class GaitOptimizer:
    """Eq. 68 over z = (x-, interior Bézier coefficients): minimise the integral of |u|^2 per step
    length subject to periodicity of the zero dynamics (the restricted map's coordinates,
    `RestrictedMap`) and of the phase at the guard, the guard at x-, the target speed, and
    inequalities: every admissibility margin of the step (normal forces and impulses, friction,
    lift-off, clearance), the torque bound, theta monotonic (`solve`). Each candidate is one
    hybrid-model step; steps are cached, so that the objective, the constraints and their
    finite-difference gradients share them.

    Raises:
        FixedPointError: the starting point's step falls (the optimiser needs one that walks a step).
    """

    CACHED_STEPS_PER_VARIABLE = 3
    """Steps kept, per decision variable, most recent first: one iteration's finite-difference points
    and its trial point (every step keeps its flows, about 20 kB on the five-link biped)."""

    BROYDEN_AGREEMENT = 0.5
    """`admissible_gait` updates the constraints' Jacobian by Broyden's rank-one formula (one step per
    iteration instead of one per variable) while the last one predicted the accepted step's drop of
    the squared residual to within this fraction, and computes it afresh by finite differences where
    it did not."""
    RESIDUAL_TOLERANCE = 1e-7
    """`admissible_gait` stops when every residual is below this, a tenth of the admissibility tolerance:
    the search's steps, integrated to 1e-7, leave the residuals a floor of about 1e-8 on which least
    squares' own tests would go on for iterations that change nothing."""
    INEQUALITY_TARGET = 1e-4
    """The scaled margin `admissible_gait` asks of every inequality: a gait on a constraint's boundary
    (the impulse's friction, the trailing foot's lift-off are where this one ends) would fail the
    admissibility check of `analyze` by rounding, so it aims just inside."""
    EIGENVALUE_TOLERANCE = 1e-10
    """Integration tolerance of the steps behind `restricted_eigenvalues`."""
    EIGENVALUE_STEP = 1e-6
    """Central-difference step of the restricted map's Jacobian in its chart: the five-link biped's map
    is so curved that steps of 1e-5 already change its eigenvalues in the second decimal
    (models/five_link/README.md)."""
    EIGENVALUE_TARGET_MARGIN = 0.02
    """How far inside max_eigenvalue the search aims: a least-squares residual that is zero once the
    bound holds stops on the boundary's outside, so it aims at the bound less this."""
    EIGENVALUE_WEIGHT = 1e-2
    """Weight of the bound's residual against the constraints' (of order 1): small, so that least
    squares cannot buy a smaller spectral radius with a gait that is not periodic (the linearisation
    of a map at a point that is not its fixed point); within the constraints' null space a Gauss-Newton
    step does not depend on the weight."""
    EIGENVALUE_GRADIENT_STEP = 1e-3
    """Forward-difference step of the spectral radius's gradient in z (it carries the Jacobian's error
    of about EIGENVALUE_TOLERANCE / EIGENVALUE_STEP = 1e-4, so a smaller one would differentiate noise)."""

    def __init__(self, builder: GaitBuilder, problem: GaitProblem, z0: np.ndarray, chart: list[str] | None = None,
                 workers: int = 1):
        self.builder, self.problem, self.workers = builder, problem, workers
        self.robot, self.model = builder.robot, builder.model
        self._cache: OrderedDict[bytes, GaitStep | None] = OrderedDict()
        self._eigenvalues: OrderedDict[bytes, np.ndarray | None] = OrderedDict()
        self._cache_size = self.CACHED_STEPS_PER_VARIABLE * (len(z0) + 1)
        self.evaluations = 0
        self.fresh_jacobians = 0
        """Finite-difference Jacobians of the constraints computed (the other iterations' are Broyden's)."""
        self._weight = self.robot.mass * 9.81
        first = self.step(z0)
        if first is None:
            raise FixedPointError("the optimiser's starting gait falls within its first step: " + self._last_fall)
        x0, interior0 = self.split(z0)
        self.chart = chart
        self._rho = RestrictedMap(self.model, builder.controller(x0, interior0), x0, chart)
        """The restricted map at z0: its chart's coordinates are the zero dynamics' whose periodicity counts."""
        self._eigenvalue_model = HybridModel(self.robot, self.model.ground, self.model.controller,
                                             tolerance=self.EIGENVALUE_TOLERANCE,
                                             max_step_duration=self.model.max_step_duration,
                                             min_hip_height=self.model.min_hip_height)
        self.inequality_names = list(self.margins(first))

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(x-, interior coefficients or None) of a decision vector."""
        n = len(self.robot.section_names)
        interior = z[n:].reshape(len(self.builder.outputs), self.builder.degree - 3) if len(z) > n else None
        return np.asarray(z[:n], float), interior

    def step(self, z: np.ndarray) -> GaitStep | None:
        """The candidate's step, or None where it falls (then every constraint is violated)."""
        key = np.asarray(z, float).tobytes()
        if key in self._cache:
            self._cache.move_to_end(key)
            return self._cache[key]
        self.evaluations += 1
        try:
            self._cache[key] = walk_gait_step(self.builder, *self.split(z))
        except BipedsimError as exc:
            self._cache[key], self._last_fall = None, str(exc)
        if len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return self._cache[key]

    def margins(self, gait: GaitStep) -> dict[str, float]:
        """Every inequality's scaled margin (positive: it holds), by name."""
        out = {}
        for name, margin in gait.step.margins.items():
            out[name] = float(margin) / margin_scale(name, self._weight)
        limit = self.problem.torque_limit
        out["peak torque below the limit"] = (limit - gait.peak_torque) / limit
        out["theta increasing"] = gait.theta_rate_min - self.problem.min_theta_rate
        if self.problem.min_clearance:
            out["swing clearance above the target"] = (gait.step.swing_clearance - self.problem.min_clearance) / 0.01
        return out

    def equality(self, z: np.ndarray) -> np.ndarray:
        """Periodicity of the zero dynamics and of the phase at the guard, the guard at x- (in cm) and the
        speed error (relative)."""
        x, _ = self.split(z)
        q, v = self.model.state(x)
        guard = self.model.guard_value(self.model.section, np.concatenate([q, v])) / 0.01
        gait = self.step(z)
        if gait is None:
            return np.full(self._rho.dimension + 3, 1.0)
        speed = gait.step.step_length / gait.step.duration
        periodicity = self._rho.coordinates(gait.x_next) - self._rho.coordinates(gait.x_minus)
        return np.concatenate([periodicity, [gait.end_phase - 1.0, guard,
                               (speed - self.problem.target_speed) / self.problem.target_speed]])

    def inequality(self, z: np.ndarray) -> np.ndarray:
        gait = self.step(z)
        if gait is None:
            return np.full(len(self.inequality_names), -1.0)
        margins = self.margins(gait)
        return np.array([margins.get(name, -1.0) for name in self.inequality_names])

    def objective(self, z: np.ndarray) -> float:
        """Eq. 68: the integral of |u|^2 over the step per step length, N^2 m s."""
        gait = self.step(z)
        return 1e6 if gait is None else gait.torque_integral / gait.step.step_length

    def restricted_eigenvalues(self, z: np.ndarray) -> np.ndarray | None:
        """Eigenvalues of the restricted Poincaré map's Jacobian (Theorem 15; `RestrictedMap` in the
        optimiser's chart) at the candidate's x-, under its controller with the deadbeat correction on
        (the builder's `deadbeat_fraction`, else 0.5): central differences of EIGENVALUE_STEP at
        EIGENVALUE_TOLERANCE. At a periodic gait they are the gait's; elsewhere those of the map
        linearised at x-. None where a step falls."""
        key = np.asarray(z, float).tobytes()
        if key not in self._eigenvalues:
            x, interior = self.split(z)
            params = self.builder.params(x, interior)
            params["deadbeat_fraction"] = params.get("deadbeat_fraction") or 0.5
            model = self._eigenvalue_model
            model.controller = HZDController(self.robot, params)
            try:
                rho = RestrictedMap(model, model.controller, x, self.chart)
                J = central_difference_jacobian(rho, rho.coordinates(x), self.EIGENVALUE_STEP, self.workers)
                self._eigenvalues[key] = np.linalg.eigvals(J)
            except BipedsimError:
                self._eigenvalues[key] = None
            if len(self._eigenvalues) > self._cache_size:
                self._eigenvalues.popitem(last=False)
        return self._eigenvalues[key]

    def eigenvalue_margin(self, z: np.ndarray) -> float:
        """max_eigenvalue less the restricted map's spectral radius (-1, a spectral radius of
        max_eigenvalue + 1, where a step falls)."""
        eigenvalues = self.restricted_eigenvalues(z)
        return -1.0 if eigenvalues is None else self.problem.max_eigenvalue - float(np.abs(eigenvalues).max())

    def admissible_gait(self, z0: np.ndarray, progress: Callable[[str, int, dict[str, float]], None] | None = None,
                        max_iterations: int = 200) -> OptimizedGait:
        """An admissible periodic gait at the target speed near z0: trust-region least squares (scipy's
        `least_squares`) on the equalities and the violated inequalities, at most `max_iterations`
        iterations. The constraints' Jacobian is Broyden's update of the last one while that predicted
        the step well (BROYDEN_AGREEMENT), else forward differences of 1e-6 max(1, |z_i|), its columns
        in `workers` processes. With `problem.max_eigenvalue`, a violated bound on the restricted map's
        spectral radius is one more residual, its gradient by forward differences of
        EIGENVALUE_GRADIENT_STEP. `progress(phase, iteration, {quantity: value})` once per Jacobian."""
        from scipy.optimize import least_squares

        tick = progress or (lambda *args: None)
        bound = self.problem.max_eigenvalue
        iteration = [0]
        last: dict[str, np.ndarray] = {}
        """The last iteration's z, constraints and their Jacobian."""

        def constraints(z: np.ndarray) -> np.ndarray:
            return np.concatenate([self.equality(z), np.minimum(self.inequality(z) - self.INEQUALITY_TARGET, 0.0)])

        def aimed(z: np.ndarray) -> float:
            return self.EIGENVALUE_WEIGHT * min(self.eigenvalue_margin(z) - self.EIGENVALUE_TARGET_MARGIN, 0.0)

        def residual(z: np.ndarray) -> np.ndarray:
            r = constraints(z)
            return r if bound is None else np.append(r, aimed(z))

        def secant_fits(z: np.ndarray, r: np.ndarray) -> bool:
            """Did the last Jacobian predict the accepted step's drop of |r|^2 to within BROYDEN_AGREEMENT?"""
            if "J" not in last:
                return False
            predicted = last["r"] + last["J"] @ (z - last["z"])
            drop = last["r"] @ last["r"] - predicted @ predicted
            return drop > 0 and (last["r"] @ last["r"] - r @ r) >= self.BROYDEN_AGREEMENT * drop

        def jacobian(z: np.ndarray) -> np.ndarray:
            base = constraints(z)
            if secant_fits(z, base):
                J = broyden_update(last["J"], z - last["z"], base - last["r"])
            else:
                J = self._forward_differences(constraints, z, base)
                self.fresh_jacobians += 1
            last.update(z=z.copy(), r=base, J=J)
            iteration[0] += 1
            report = {"largest violation": float(np.abs(base).max()), "finite-difference Jacobians": self.fresh_jacobians}
            if bound is not None:
                margin = np.array([aimed(z)])
                row = np.zeros((1, len(z))) if margin[0] == 0 else self._forward_differences(
                    lambda z: np.array([aimed(z)]), z, margin, self.EIGENVALUE_GRADIENT_STEP)
                J = np.vstack([J, row])
                report["spectral radius"] = bound - self.eigenvalue_margin(z)
            tick("admissible gait", iteration[0], report)
            return J

        def stop(intermediate_result) -> None:
            if np.abs(intermediate_result.fun).max() < self.RESIDUAL_TOLERANCE or iteration[0] >= max_iterations:
                raise StopIteration

        found = least_squares(residual, z0, jac=jacobian, method="trf", xtol=1e-10, ftol=1e-12, gtol=1e-12,
                              callback=stop)
        message = found.message
        if found.status == -2:
            message = (f"every residual below {self.RESIDUAL_TOLERANCE:g}" if np.abs(found.fun).max() < self.RESIDUAL_TOLERANCE
                       else f"{max_iterations} iterations")
        return self._result(found.x, iteration[0], f"least squares: {message}")

    def solve(self, z0: np.ndarray, max_iterations: int = 60,
              progress: Callable[[str, int, dict[str, float]], None] | None = None) -> OptimizedGait:
        """Eq. 68 from z0: `admissible_gait`, then scipy's trust-region SQP (`trust-constr`, BFGS
        Hessians, forward-difference gradients in `workers` processes) under every constraint from
        there; the first phase's gait is kept where the second ends on one that is not admissible or
        costs more.
        `progress` as `admissible_gait`'s."""
        from scipy.optimize import BFGS, NonlinearConstraint, minimize

        tick = progress or (lambda *args: None)
        first = self.admissible_gait(z0, progress)
        iteration = [0]

        def callback(z: np.ndarray, state) -> bool:
            iteration[0] += 1
            tick("eq. 68", iteration[0], {"cost": float(state.fun), "largest violation": float(state.constr_violation)})
            return False

        n_equalities = len(self.equality(first.z))
        rows: dict[str, Any] = {}

        def derivatives(z: np.ndarray) -> np.ndarray:
            """d(objective, equality, inequality)/dz by `_forward_differences`: one set of steps for all
            three, computed once per point."""
            if rows.get("z") != z.tobytes():
                def f(z: np.ndarray) -> np.ndarray:
                    return np.concatenate([[self.objective(z)], self.equality(z), self.inequality(z)])
                rows.update(z=z.tobytes(), J=self._forward_differences(f, z, f(z)))
            return rows["J"]

        result = minimize(self.objective, first.z, method="trust-constr", jac=lambda z: derivatives(z)[0], hess=BFGS(),
                          constraints=[NonlinearConstraint(self.equality, 0.0, 0.0, hess=BFGS(),
                                                           jac=lambda z: derivatives(z)[1:1 + n_equalities]),
                                       NonlinearConstraint(self.inequality, 0.0, np.inf, hess=BFGS(),
                                                           jac=lambda z: derivatives(z)[1 + n_equalities:])],
                          callback=callback, options={"maxiter": max_iterations, "initial_tr_radius": 0.02,
                                                      "xtol": 1e-9, "gtol": 1e-6})
        if self._admissible(result.x) and not (first.success and first.cost <= self.objective(result.x)):
            return self._result(result.x, iteration[0], f"eq. 68: {result.message}")
        return self._result(first.z, iteration[0], f"eq. 68: {result.message}; it ended on a gait that is not "
                                                   "admissible or costs more: the first phase's gait is kept")

    def _forward_differences(self, f: Callable[[np.ndarray], np.ndarray], z: np.ndarray, fz: np.ndarray,
                             step: float | None = None) -> np.ndarray:
        """df/dz by forward differences, fz = f(z), of `step` in every z_i (default 1e-6 max(1, |z_i|)),
        the columns in `workers` forked processes (`forked_map`); the steps walked in a worker are
        counted in `evaluations` too."""
        steps = 1e-6 * np.maximum(1.0, np.abs(z)) if step is None else np.full(len(z), step)
        start = self.evaluations

        def counted(point: np.ndarray) -> tuple[np.ndarray, int]:
            before = self.evaluations
            return f(point), self.evaluations - before

        columns = forked_map(counted, [z + h * e for h, e in zip(steps, np.eye(len(z)))], self.workers)
        self.evaluations = start + sum(walked for _, walked in columns)
        return np.column_stack([(fp - fz) / h for (fp, _), h in zip(columns, steps)])

    def _result(self, z: np.ndarray, iterations: int, message: str) -> OptimizedGait:
        gait = self.step(z)
        if gait is None:
            raise FixedPointError(f"the optimiser ended on a gait that falls ({message})")
        margins = self.margins(gait)
        if self.problem.max_eigenvalue is not None:
            margins["restricted spectral radius below the bound"] = self.eigenvalue_margin(z)
        return OptimizedGait(z, gait, margins, self.objective(z), iterations, self.evaluations,
                             self._admissible(z), message)

    def _admissible(self, z: np.ndarray, tolerance: float = 1e-6) -> bool:
        """Every equality within `tolerance` and every inequality (the eigenvalue bound too, when set)
        above -`tolerance`."""
        bounded = self.problem.max_eigenvalue is None or self.eigenvalue_margin(z) > -tolerance
        return bool(np.abs(self.equality(z)).max() < tolerance and self.inequality(z).min() > -tolerance and bounded)


@dataclass(frozen=True)
class GaitDesign:
    """What a gait search starts from besides its problem: the virtual constraints' outputs, phase
    function and Bézier degree, the zero dynamics' chart (`RestrictedMap`), the HZD controller's other
    settings, and the starting decision vector z0 = (x-, interior coefficients)."""

    outputs: list[str]
    phase_function: str
    degree: int
    chart: list[str] | None
    settings: dict[str, Any]
    z0: np.ndarray


@dataclass
class DesignedGait:
    """`design_gait`'s result: the search's gait, the HZD parameters of the closed loop (the design's
    settings, deadbeat correction included), its fixed point at the analysis tolerance, the
    restricted and full-state eigenvalues there, and the seconds each part took."""

    search: OptimizedGait
    params: dict[str, Any]
    fixed_point: Any
    """The full-state `FixedPoint` of the closed loop on the hybrid engine."""
    restricted_eigenvalues: np.ndarray
    seconds: dict[str, float]
    steps_evaluated: int
    """Hybrid-model steps the search walked (the eigenvalue bound's return maps not counted)."""


def design_gait(model: HybridModel, analysis_model: HybridModel, design: GaitDesign, problem: GaitProblem,
                progress: Callable[[str, int, dict[str, float]], None] | None = None,
                minimize_cost: bool = False, workers: int = 1) -> DesignedGait:
    """A periodic HZD gait from a cold start (tutorial sec. 5.4), then its closed-loop analysis.

    The search (on `model`, whose controller it replaces, with the correction off: the gait's ends are
    on Z by construction) is `GaitOptimizer.admissible_gait` without the eigenvalue bound, then, with
    `problem.max_eigenvalue`, again from there with it (with `minimize_cost`, the first is
    `GaitOptimizer.solve`: eq. 68 after the search). The bound's gradient costs a restricted
    map's Jacobian per variable: only near a periodic gait is it worth that. The analysis, on
    `analysis_model` (the same robot and ground at the analysis tolerance), runs the gait under the
    design's settings: the full-state fixed point and eigenvalues by Newton from the search's x-, and
    the restricted map's (Theorem 15) in the design's chart. Every finite-difference Jacobian's columns
    are computed in `workers` forked processes; the result does not depend on their number.

    Raises:
        FixedPointError: the start falls within its first step, or Newton fails on the closed loop.
    """
    from time import perf_counter

    from bipedsim.analysis.poincare import find_fixed_point

    seconds: dict[str, float] = {}
    start = perf_counter()
    builder = GaitBuilder(model, design.outputs, design.phase_function, design.degree,
                          settings={**design.settings, "deadbeat_fraction": 0.0})
    optimizer = GaitOptimizer(builder, replace(problem, max_eigenvalue=None), design.z0, design.chart, workers)
    search = (optimizer.solve if minimize_cost else optimizer.admissible_gait)(design.z0, progress=progress)
    seconds["search"], steps = perf_counter() - start, optimizer.evaluations
    if problem.max_eigenvalue is not None:
        optimizer = GaitOptimizer(builder, problem, search.z, design.chart, workers)
        search = optimizer.admissible_gait(search.z, progress)
        seconds["eigenvalue bound"] = perf_counter() - start - seconds["search"]
        steps += optimizer.evaluations
    start = perf_counter()
    x, interior = optimizer.split(search.z)
    params = {**builder.params(x, interior), **design.settings}
    analysis_model.controller = HZDController(model.robot, params)
    fixed_point = find_fixed_point(analysis_model.return_map, x, step=1e-6, neutral=model.robot.neutral_section_index,
                                   workers=workers)
    params["x_minus"] = dict(zip(model.robot.section_names, map(float, fixed_point.x)))  # the orbit's, to 1e-11
    rho = RestrictedMap(analysis_model, analysis_model.controller, fixed_point.x, design.chart)
    restricted = find_fixed_point(rho, rho.coordinates(fixed_point.x), step=1e-6, workers=workers)
    seconds["analysis"] = perf_counter() - start
    return DesignedGait(search, params, fixed_point, restricted.eigenvalues, seconds, steps)
