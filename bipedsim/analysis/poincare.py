"""Poincaré analysis of a return map: Newton fixed point, Jacobian by finite differences (central at
the fixed point), eigenvalues.

A return map is any function x -> P(x) on section coordinates: the hybrid model's
(`HybridModel.return_map`) or the MuJoCo loop's (`Simulation.return_map`), each on the guard of the
scenario's section domain. A fixed point x* = P(x*) is a periodic gait; it is exponentially stable
when every eigenvalue of DP(x*) lies inside the unit circle (tutorial Theorem 1).

A walker that can turn freely has a neutral coordinate, its heading: turning the whole gait turns the
next step the same way, P(x + s e_i) = P(x) + s e_i, so DP has the column e_i and an eigenvalue 1 that
says nothing about stability. Such coordinates are held at their starting value; the fixed point and
its eigenvalues are those of the map on the others (the quotient by the symmetry).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from bipedsim.errors import FixedPointError
from bipedsim.numerics import ForkedPool, central_difference_jacobian, forward_difference_jacobian, newton

ReturnMap = Callable[[np.ndarray], np.ndarray]
NEUTRAL_TOLERANCE = 1e-4  # how far a neutral coordinate's column of DP may be from e_i
FORK_MIN_MAP_SECONDS = 0.02
"""Maps faster than this (the first one, timed) run in this process: forking the workers costs more
than they save (compass3d-divider's 10 ms maps: 0.43 s for an analysis on 2 workers, 0.29 s on 1)."""


@dataclass(frozen=True)
class FixedPoint:
    """A fixed point of a return map and its linearization.

    Attributes:
        x: the fixed point.
        residual: |P(x) - x| (max norm) at x.
        iterations: Newton iterations used.
        jacobian: DP(x) by central differences.
        eigenvalues: of the Jacobian without the neutral rows and columns, largest magnitude first.
        neutral: indices of the neutral coordinates (see the module doc); their change over a step
            is not part of the residual.
    """

    x: np.ndarray
    residual: float
    iterations: int
    jacobian: np.ndarray
    eigenvalues: np.ndarray
    neutral: tuple[int, ...] = ()

    @property
    def max_abs_eigenvalue(self) -> float:
        return float(np.abs(self.eigenvalues).max())


def jacobian(P: ReturnMap, x: np.ndarray, step: float, workers: int = 1,
             done: Callable[[], None] | None = None) -> np.ndarray:
    """DP(x) by central differences with step `step` in every coordinate, in `workers` processes,
    `done()` after each map."""
    return central_difference_jacobian(P, x, step, workers, done)


def sorted_eigenvalues(J: np.ndarray) -> np.ndarray:
    """Eigenvalues of J, largest magnitude first."""
    w = np.linalg.eigvals(J)
    return w[np.argsort(-np.abs(w), kind="stable")]


def find_fixed_point(P: ReturnMap, x0: np.ndarray, tol: float = 1e-10, max_iterations: int = 20,
                     step: float = 1e-6, neutral: tuple[int, ...] = (), workers: int = 1,
                     progress: Callable[[], None] | None = None, smooth: bool = False) -> FixedPoint:
    """Solve P(x) = x by Newton's method (`bipedsim.numerics.newton`) with finite-difference Jacobians.

    Each iteration solves (DP - I) dx = x - P(x) in the coordinates that are not `neutral` (those stay
    at their value in x0); a step that does not reduce the residual, or on which the map fails (the
    walker falls), is halved (up to 10 times). `step` is the finite-difference step of the Jacobians.
    DP steers the steps, by forward differences (n maps) if P is `smooth` at the scale of `step` (the
    rigid model's return map, integrated to a tight tolerance: `runner.analyze`), else by central
    ones (MuJoCo's, rough with contact and timestep: forward steering took bolt-walk's analysis 17
    iterations instead of 7; an HZD's restricted map, whose inner Newton solves to 1e-13: forward
    steering led the five-link gait search to a state it could not solve), and is kept between
    iterations while the steps it gives cut the residual tenfold (one map per iteration); at the
    fixed point it is computed afresh by central differences (2n maps) for the eigenvalues, the
    neutral coordinates' columns only there. Its maps run in `workers` processes forked from this
    one once per solve (unless a map takes less than FORK_MIN_MAP_SECONDS): P must be a function of
    x alone (what it changes in its own state is lost with the worker). `progress()` is called
    after every map.
    No warm-up walk is needed: an unstable orbit is found as well as a stable one.

    Raises:
        FixedPointError: no convergence to `tol` within `max_iterations`, or the map failed (the
            walker fell) at an iterate; or DP is not e_i in a neutral coordinate's column. The
            message gives the last iterate and residual.
    """
    x0 = np.asarray(x0, dtype=float)
    free = np.setdiff1d(np.arange(len(x0)), neutral)
    full: dict[str, np.ndarray | float] = {}
    pool = ForkedPool(P, workers)

    def embed(z: np.ndarray) -> np.ndarray:
        x = x0.copy()
        x[free] = z
        return x

    tick = progress or (lambda: None)

    def residual(z: np.ndarray) -> np.ndarray:
        x = embed(z)
        start = time.perf_counter()
        x_next = P(x)
        if "map seconds" not in full:  # the first map says whether forking pays
            full["map seconds"] = time.perf_counter() - start
            if full["map seconds"] < FORK_MIN_MAP_SECONDS:
                pool.workers = 1
        tick()
        return (x_next - x)[free]

    with pool:  # forked once for all the solve's Jacobians
        def derivative(z: np.ndarray, r: np.ndarray, final: bool) -> np.ndarray:
            x = embed(z)
            if smooth and not final:  # a step's: forward differences from P(x)[free] = r + x[free]
                return forward_difference_jacobian(pool, x, r + z, step, free, free, tick) - np.eye(len(free))
            full["free columns"] = central_difference_jacobian(P, x, step, done=tick, columns=free, pool=pool)
            return full["free columns"][free] - np.eye(len(free))

        solution = newton(residual, x0[free], tol=tol, max_iterations=max_iterations, jacobian=derivative,
                          final_jacobian=True, halvings=10, reuse_jacobian=True, error=FixedPointError,
                          what="Newton's method",
                          show=lambda z: np.array2string(embed(z), precision=6))
        x = embed(solution.x)
        J = np.zeros((len(x), len(x)))
        J[:, free] = full["free columns"]
        if neutral:  # their columns are needed at the fixed point only, for the check
            J[:, list(neutral)] = central_difference_jacobian(P, x, step, done=tick, columns=list(neutral), pool=pool)
    _check_neutral(J, neutral, x)
    return FixedPoint(x, solution.residual, solution.iterations, J, sorted_eigenvalues(J[np.ix_(free, free)]),
                      tuple(neutral))


def _check_neutral(J: np.ndarray, neutral: tuple[int, ...], x: np.ndarray) -> None:
    """A neutral coordinate's column of DP must be e_i: otherwise the map depends on it."""
    for i in neutral:
        deviation = np.abs(J[:, i] - np.eye(len(x))[i]).max()
        if deviation > NEUTRAL_TOLERANCE:
            raise FixedPointError(f"coordinate {i} is declared neutral, but at x = {np.array2string(x, precision=6)} "
                                  f"the return map depends on it: DP's column is {deviation:.3g} from e_{i}")
