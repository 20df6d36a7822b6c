"""The restricted Poincaré map of a hybrid zero dynamics (tutorial eqs. 8-10, Theorems 8 and 15).

With an HZD controller whose zero dynamics manifold Z = {y = 0, dy/dt = 0} is hybrid invariant (the
deadbeat correction of `controllers.hzd` makes it so), the Poincaré map sends S n Z into itself and
its restriction rho = P|Z decides the stability of the gait for fast enough output convergence.

Coordinates on S n Z (a chart): as many functions of the configuration as there are degrees of
underactuation, which with the outputs determine the state: z = (their values but the first, which
the guard fixes; all their rates). The chart is either kinematic functions
(`bipedsim.dynamics.kinematics`; on the five-link biped the stance leg's sagittal and frontal angles,
Fig. 6's q2 and q1) or, by default, the first section coordinates in section order that the outputs
leave free (on the compass the stance leg). `lift` solves y = 0, the guard and the chart's values for
the section angles, and dy/dt = 0 with the chart's rates for the section rates.
"""

from __future__ import annotations

import numpy as np

from bipedsim.dynamics.kinematics import Kinematics, kinematic_function
from bipedsim.engines.hybrid import HybridModel
from bipedsim.errors import FixedPointError
from bipedsim.numerics import newton
from controllers.hzd import HZDController


class RestrictedMap:
    """rho: S n Z -> S n Z for an HZD controller on a hybrid model (the model's section).

    Args:
        chart: kinematic function names (module doc), the one the guard fixes first; None: section
            coordinates chosen by rank.
    """

    def __init__(self, model: HybridModel, controller: HZDController, x_guess: np.ndarray,
                 chart: list[str] | None = None):
        self.model, self.controller, self.robot = model, controller, model.robot
        self._n = len(self.robot.section)
        self._x_guess = np.asarray(x_guess, dtype=float).copy()
        self._kinematics = Kinematics(self.robot)
        self._chart = [kinematic_function(self.robot, name, "chart") for name in chart] if chart else None
        J_y, V, _ = self._jacobians(self._x_guess[:self._n])
        self.free = self._free_coordinates(J_y) if chart is None else []
        """Section indices of the default chart (module doc); empty with a named chart."""
        m = len(chart) if chart else len(self.free)
        if np.linalg.matrix_rank(np.vstack([J_y, self._chart_values(self._x_guess[:self._n], V)[1]])) < self._n:
            raise FixedPointError(f"the chart {chart or self.free} and the outputs do not determine the state")
        self.dimension = 2 * m - 1

    def _free_coordinates(self, J_y: np.ndarray) -> list[int]:
        """The section coordinates the outputs leave free (module doc), greedily in section order."""
        n = self._n
        free: list[int] = []
        for i in range(n):
            if len(free) == n - J_y.shape[0]:
                break
            if np.linalg.matrix_rank(np.vstack([J_y, np.eye(n)[free + [i]]])) == J_y.shape[0] + len(free) + 1:
                free.append(i)
        if not free:
            raise FixedPointError("the outputs fix every section coordinate: no zero dynamics")
        return free

    def _velocity_map(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, V) at section angles: V maps section rates to the full velocity (linear at fixed angles,
        the stance foot held), so that outputs and chart functions that depend on the base (the stance
        leg's angles) have their rates right too."""
        n = self._n
        q, _ = self.model.state(np.concatenate([angles, np.zeros(n)]))
        return q, np.column_stack([self.model.state(np.concatenate([angles, e]))[1] for e in np.eye(n)])

    def _jacobians(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(d y / d section rates, V, q) at section angles (`_velocity_map`)."""
        q, V = self._velocity_map(angles)
        return self.controller.outputs(q, np.zeros(self.robot.nv))[2] @ V, V, q

    def _chart_values(self, angles: np.ndarray, V: np.ndarray, q: np.ndarray | None = None):
        """(values, rows): the chart's values at the section angles and the rows that take section rates
        to the chart's rates."""
        if self._chart is None:
            return angles[self.free], np.eye(self._n)[self.free]
        if q is None:
            q, _ = self.model.state(np.concatenate([angles, np.zeros(self._n)]))
        self._kinematics.update(q, np.zeros(self.robot.nv))
        values = [f(self._kinematics) for f in self._chart]
        return np.array([x for x, _, _ in values]), np.array([g for _, g, _ in values]) @ V

    def coordinates(self, x: np.ndarray) -> np.ndarray:
        angles, rates = x[:self._n], x[self._n:]
        if self._chart is None:
            return np.concatenate([angles[self.free[1:]], rates[self.free]])
        q, V = self._velocity_map(angles)
        values, rows = self._chart_values(angles, V, q)
        return np.concatenate([values[1:], rows @ rates])

    def lift(self, z: np.ndarray) -> np.ndarray:
        """The section state on S n Z with coordinates z: Newton from the x_guess the map was made with,
        whatever was lifted before, so that rho(z) depends on z alone (and a Jacobian's columns may be
        computed in any order, in any process)."""
        controller, n = self.controller, self._n
        k = self.dimension // 2

        def residual(angles: np.ndarray) -> np.ndarray:
            q, v = self.model.state(np.concatenate([angles, np.zeros(n)]))
            y = controller.outputs(q, v)[0]
            guard = self.model.guard_value(self.model.section, np.concatenate([q, v]))
            values = self._chart_values(angles, np.zeros((self.robot.nv, n)), q)[0]
            return np.concatenate([y, [guard], values[1:] - z[:k]])

        angles = newton(residual, self._x_guess[:n].copy(), tol=1e-13, forward=True, error=FixedPointError,
                        what=f"the state on the zero dynamics manifold and the section for z = {z}").x
        # Rates: dy/dt = 0 and the chart's rates given.
        J_y, V, q = self._jacobians(angles)
        A = np.vstack([J_y, self._chart_values(angles, V, q)[1]])
        rates = np.linalg.solve(A, np.concatenate([np.zeros(J_y.shape[0]), z[k:]]))
        return np.concatenate([angles, rates])

    def __call__(self, z: np.ndarray) -> np.ndarray:
        return self.coordinates(self.model.return_map(self.lift(z)))
