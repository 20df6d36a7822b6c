"""The restricted Poincaré map of a hybrid zero dynamics (tutorial eqs. 8-10, Theorems 8 and 15).

With an HZD controller whose zero dynamics manifold Z = {y = 0, dy/dt = 0} is hybrid invariant (the
deadbeat correction of `controllers.hzd` makes it so), the Poincaré map sends S n Z into itself and
its restriction rho = P|Z decides the stability of the gait for fast enough output convergence.

Coordinates on S n Z: as many section coordinates as there are degrees of underactuation, the first
ones (in section order) that the outputs leave free, i.e. that with the outputs' Jacobian make a
full-rank system at the guess (on the compass the stance leg; on the five-link biped the torso's roll
and pitch, whichever outputs h0 holds): z = (their angles but the first, which the guard fixes; all
their rates).
`lift` solves y = 0 and the guard for the section angles and dy/dt = 0 for the section rates.
"""

from __future__ import annotations

import numpy as np

from bipedsim.engines.hybrid import HybridModel
from bipedsim.errors import FixedPointError
from bipedsim.numerics import newton
from controllers.hzd import HZDController


class RestrictedMap:
    """rho: S n Z -> S n Z for an HZD controller on a hybrid model (the model's section)."""

    def __init__(self, model: HybridModel, controller: HZDController, x_guess: np.ndarray):
        self.model, self.controller, self.robot = model, controller, model.robot
        self._section_q = np.array([c.q_index for c in self.robot.section])
        self._x_guess = np.asarray(x_guess, dtype=float).copy()
        self.free = self._free_coordinates()
        """Section indices of the zero dynamics' coordinates (module doc)."""
        self.dimension = 2 * len(self.free) - 1

    def _free_coordinates(self) -> list[int]:
        """The section coordinates the outputs leave free (module doc), greedily in section order."""
        n = len(self._section_q)
        J_y = self._output_jacobian(self._x_guess[:n])
        free: list[int] = []
        for i in range(n):
            if len(free) == n - J_y.shape[0]:
                break
            if np.linalg.matrix_rank(np.vstack([J_y, np.eye(n)[free + [i]]])) == J_y.shape[0] + len(free) + 1:
                free.append(i)
        if not free:
            raise FixedPointError("the outputs fix every section coordinate: no zero dynamics")
        return free

    def _output_jacobian(self, angles: np.ndarray) -> np.ndarray:
        """d y / d (section rates) at section angles: the outputs' Jacobian times the map from section
        rates to the full velocity (linear at fixed angles, the stance foot held), so that outputs that
        depend on the base (the stance leg angle) are right too."""
        n = len(self._section_q)
        q, _ = self.model.state(np.concatenate([angles, np.zeros(n)]))
        V = np.column_stack([self.model.state(np.concatenate([angles, e]))[1] for e in np.eye(n)])
        return self.controller.outputs(q, np.zeros(self.robot.nv))[2] @ V

    def coordinates(self, x: np.ndarray) -> np.ndarray:
        n = len(self._section_q)
        angles, rates = x[:n], x[n:]
        return np.concatenate([angles[self.free[1:]], rates[self.free]])

    def lift(self, z: np.ndarray) -> np.ndarray:
        """The section state on S n Z with coordinates z."""
        controller = self.controller
        n = len(self._section_q)
        k = len(self.free) - 1

        def residual(angles: np.ndarray) -> np.ndarray:
            q, v = self.model.state(np.concatenate([angles, np.zeros(n)]))
            y = controller.outputs(q, v)[0]
            guard = self.model.guard_value(self.model.section, np.concatenate([q, v]))
            return np.concatenate([y, [guard], angles[self.free[1:]] - z[:k]])

        angles = newton(residual, self._x_guess[:n].copy(), tol=1e-13, forward=True, error=FixedPointError,
                        what=f"the state on the zero dynamics manifold and the section for z = {z}").x
        # Rates: dy/dt = 0 and the free rates given.
        J_y = self._output_jacobian(angles)
        A = np.vstack([J_y, np.eye(n)[self.free]])
        rates = np.linalg.solve(A, np.concatenate([np.zeros(J_y.shape[0]), z[k:]]))
        x = np.concatenate([angles, rates])
        self._x_guess = x
        return x

    def __call__(self, z: np.ndarray) -> np.ndarray:
        return self.coordinates(self.model.return_map(self.lift(z)))
