"""Newton's method with a finite-difference Jacobian: the one solver behind levelled feet, states on
a zero dynamics manifold, the SHS ally's hip coordinates and Poincaré fixed points.

A residual is any function x -> r(x) with as many outputs as inputs. Each iteration computes the
Jacobian (or, with `reuse_jacobian`, first tries the last one), stops when max |r| < tol, and
otherwise takes the Newton step, halved while it does not reduce the residual (at most `halvings`
times; 0: the plain step) or while the residual cannot be evaluated there (a `BipedsimError`: a
walker that falls).

`forked_map` spreads independent evaluations (a finite-difference Jacobian's columns) over processes
forked from this one, which inherit the model they evaluate.
"""

from __future__ import annotations

import multiprocessing
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from bipedsim.errors import BipedsimError

Residual = Callable[[np.ndarray], np.ndarray]
_CHORD_CONTRACTION = 0.1
"""A step with a kept Jacobian is taken if it multiplies the residual by at most this."""


_forked_task: Callable | None = None
"""The function `forked_map`'s workers apply: set before they fork, so they inherit it with its state."""
_in_worker = False
"""True in a `forked_map` worker, where a nested `forked_map` runs serially (pool workers cannot fork)."""


def _start_worker() -> None:
    global _in_worker
    _in_worker = True


def _apply_forked_task(item):
    return _forked_task(item)


class ForkedPool:
    """Processes forked from this one to apply f to items, kept for several maps (the Jacobians of one
    Newton solve) so that they fork once: they inherit f and everything it holds (a model, a
    controller, caches), so only the items and the results are pickled. Serial with one worker or
    one item, and inside a worker; `workers` may be changed until the first map forks. A context
    manager: the processes end with it."""

    def __init__(self, f: Callable, workers: int):
        self.f, self.workers = f, workers
        self._pool = None

    def map(self, items: Sequence, done: Callable[[], None] | None = None) -> list:
        """[f(item) for item in items]; `done()` is called in this process as each result comes in
        (a progress bar's tick)."""
        global _forked_task
        if self.workers <= 1 or len(items) <= 1 or _in_worker:
            results = map(self.f, items)
        else:
            if self._pool is None:
                # The workers inherit f as they fork (also one the pool forks again to replace a lost
                # worker): it stays set while the pool lives.
                self._previous_task, _forked_task = _forked_task, self.f
                self._pool = multiprocessing.get_context("fork").Pool(self.workers, initializer=_start_worker)
            results = self._pool.imap(_apply_forked_task, items)
        out = []
        for result in results:
            out.append(result)
            if done:
                done()
        return out

    def __enter__(self) -> "ForkedPool":
        return self

    def __exit__(self, *exc) -> None:
        global _forked_task
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool, _forked_task = None, self._previous_task


def forked_map(f: Callable, items: Sequence, workers: int, done: Callable[[], None] | None = None) -> list:
    """[f(item) for item in items] in `workers` processes forked for this map (`ForkedPool`)."""
    with ForkedPool(f, min(workers, len(items))) as pool:
        return pool.map(items, done)


def broyden_update(J: np.ndarray, dx: np.ndarray, df: np.ndarray) -> np.ndarray:
    """Broyden's rank-one update of a Jacobian J after a step dx that changed f by df: the least change
    to J (in the Frobenius norm) that maps dx to df."""
    return J + np.outer(df - J @ dx, dx) / float(dx @ dx)


def forward_difference_jacobian(pool: ForkedPool, x: np.ndarray, fx: np.ndarray, step: float, columns: Sequence[int],
                                rows: Sequence[int] | slice, done: Callable[[], None] | None = None) -> np.ndarray:
    """Rows `rows` of df/dx at x by forward differences from fx = f(x)[rows], in the coordinates
    `columns` (one column each), with f = pool.f evaluated in the pool: half the evaluations of
    central differences, for a Jacobian that only steers Newton's steps."""
    unit = np.eye(len(x))
    values = pool.map([x + step * unit[i] for i in columns], done)
    return np.column_stack([(value[rows] - fx) / step for value in values])


def central_difference_jacobian(f: Residual, x: np.ndarray, step: float, workers: int = 1,
                                done: Callable[[], None] | None = None, columns: Sequence[int] | None = None,
                                pool: ForkedPool | None = None) -> np.ndarray:
    """df/dx at x by central differences with step `step`, in the coordinates `columns` (default: all;
    the result has one column per coordinate); the evaluations in `pool` (a `ForkedPool` of f) or in
    `workers` processes forked for them, `done()` after each."""
    columns = range(len(x)) if columns is None else columns
    unit = np.eye(len(x))
    points = [x + sign * step * unit[i] for i in columns for sign in (1.0, -1.0)]
    values = pool.map(points, done) if pool is not None else forked_map(f, points, workers, done)
    return np.column_stack([(values[2 * k] - values[2 * k + 1]) / (2 * step) for k in range(len(columns))])


@dataclass(frozen=True)
class NewtonSolution:
    """A root: x, max |r(x)|, the iterations taken and (if asked for) the Jacobian at x."""

    x: np.ndarray
    residual: float
    iterations: int
    jacobian: np.ndarray | None


def newton(residual: Residual, x0: np.ndarray, *, tol: float, max_iterations: int = 20, step: float = 1e-7,
           forward: bool = False, jacobian: Callable[[np.ndarray, np.ndarray, bool], np.ndarray] | None = None,
           final_jacobian: bool = False, halvings: int = 0, reuse_jacobian: bool = False,
           error: type[BipedsimError] = BipedsimError, what: str = "Newton's method",
           show: Callable[[np.ndarray], str] | None = None) -> NewtonSolution:
    """Solve residual(x) = 0 from x0.

    Args:
        tol: convergence when max |residual| < tol.
        step: finite-difference step of the Jacobian (unless `jacobian` is given).
        forward: forward differences (one residual per coordinate, for costly residuals) instead of
            central ones.
        jacobian: (x, r, final) -> d residual / dx at x, if it is better computed otherwise: r is the
            residual at x, and `final` says that x is the root, whose Jacobian the solution reports
            (the steps' Jacobians may be cheaper, less accurate ones).
        final_jacobian: compute the Jacobian at the root too (it is in the solution; else None).
        halvings: how often a step that does not reduce the residual is halved (see the module doc).
        reuse_jacobian: keep the last Jacobian for the next step (a chord step: one residual instead
            of a Jacobian's worth) while such a step cuts the residual tenfold (_CHORD_CONTRACTION);
            otherwise compute it afresh at the iterate and take the Newton step. The final Jacobian is
            always fresh.
        error, what, show: the exception raised on failure, the name of the solve in its message, and
            how an iterate is written there (default: the array itself).

    Raises:
        error: no convergence within `max_iterations`, no step that reduces the residual, or (without
            halvings) a residual that cannot be evaluated. The message names the iterate and residual.
    """
    show = show or (lambda x: np.array2string(x, precision=6))
    x = np.asarray(x0, dtype=float)

    def derivative(x: np.ndarray, r: np.ndarray, final: bool) -> np.ndarray:
        if jacobian is not None:
            return jacobian(x, r, final)
        if forward:
            return forward_difference_jacobian(ForkedPool(residual, 1), x, r, step, range(len(x)), slice(None))
        return central_difference_jacobian(residual, x, step)

    J_kept = None
    try:
        r = residual(x)
        for iteration in range(1, max_iterations + 1):
            converged = np.abs(r).max() < tol
            if converged and not final_jacobian:
                return NewtonSolution(x, float(np.abs(r).max()), iteration - 1, None)
            if J_kept is not None and not converged:
                dx = np.linalg.solve(J_kept, -r)
                r_new = _try(residual, x + dx, len(r))
                if np.abs(r_new).max() <= _CHORD_CONTRACTION * np.abs(r).max():  # the chord step did its job
                    x, r = x + dx, r_new
                    continue
            J = derivative(x, r, final=converged)
            J_kept = J if reuse_jacobian else None
            if converged:
                return NewtonSolution(x, float(np.abs(r).max()), iteration - 1, J)
            dx = np.linalg.solve(J, -r)
            if not halvings:
                x = x + dx
                r = residual(x)
                continue
            for _ in range(halvings):
                x_new = x + dx
                r_new = _try(residual, x_new, len(r))
                if np.abs(r_new).max() < np.abs(r).max():
                    break
                dx = dx / 2
            if not np.isfinite(r_new).all():
                raise error(f"{what} found no step from x = {show(x)} that reduces the residual "
                            f"{np.abs(r).max():.3g}")
            x, r = x_new, r_new
    except np.linalg.LinAlgError as exc:
        raise error(f"{what}: singular Jacobian at x = {show(x)}") from exc
    except BipedsimError as exc:
        if isinstance(exc, error) and str(exc).startswith(what):
            raise
        raise error(f"{what} failed at x = {show(x)}: {exc}") from exc
    raise error(f"{what} did not converge in {max_iterations} iterations: x = {show(x)}, residual "
                f"{np.abs(r).max():.3g} (tolerance {tol:g})")


def _try(residual: Residual, x: np.ndarray, n: int) -> np.ndarray:
    """residual(x), or infinities where it cannot be evaluated (a `BipedsimError`: a walker that falls)."""
    try:
        return residual(x)
    except BipedsimError:
        return np.full(n, np.inf)
