"""The restricted Poincaré map of a hybrid zero dynamics (tutorial eqs. 8-10, Theorems 8 and 15).

With an HZD controller whose zero dynamics manifold Z = {y = 0, dy/dt = 0} is hybrid invariant (the
deadbeat correction of `controllers.hzd` makes it so), the Poincaré map sends S n Z into itself and
its restriction rho = P|Z decides the stability of the gait for fast enough output convergence.

Coordinates on S n Z: the section joints that are not controlled outputs ("unactuated" in the
relabeled frame) give z = (their angles but the first, which the guard fixes; all their rates).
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
        robot = self.robot
        self._section_q = np.array([c.q_index for c in robot.section])
        self._section_v = robot.section_velocity_index
        outputs = set(controller.output_q_index.tolist())
        self._free = [i for i in range(len(self._section_q)) if self._section_q[i] not in outputs]
        if not self._free:
            raise FixedPointError("the HZD outputs control every section joint: no zero dynamics")
        self._x_guess = np.asarray(x_guess, dtype=float).copy()
        self.dimension = 2 * len(self._free) - 1

    def coordinates(self, x: np.ndarray) -> np.ndarray:
        n = len(self._section_q)
        angles, rates = x[:n], x[n:]
        return np.concatenate([angles[self._free[1:]], rates[self._free]])

    def lift(self, z: np.ndarray) -> np.ndarray:
        """The section state on S n Z with coordinates z."""
        robot, controller = self.robot, self.controller
        n = len(self._section_q)
        k = len(self._free) - 1

        def residual(angles: np.ndarray) -> np.ndarray:
            q, v = self.model.state(np.concatenate([angles, np.zeros(n)]))
            y = controller.outputs(q, v)[0]
            guard = self.model.guard_value(self.model.section, np.concatenate([q, v]))
            return np.concatenate([y, [guard], angles[self._free[1:]] - z[:k]])

        angles = newton(residual, self._x_guess[:n].copy(), tol=1e-13, forward=True, error=FixedPointError,
                        what=f"the state on the zero dynamics manifold and the section for z = {z}").x
        # Rates: dy/dt = J_y v = 0 and the free rates given.
        q, _ = self.model.state(np.concatenate([angles, np.zeros(n)]))
        J_y = controller.outputs(q, np.zeros(robot.nv))[2][:, self._section_v]
        A = np.vstack([J_y, np.eye(n)[self._free]])
        rates = np.linalg.solve(A, np.concatenate([np.zeros(J_y.shape[0]), z[k:]]))
        x = np.concatenate([angles, rates])
        self._x_guess = x
        return x

    def __call__(self, z: np.ndarray) -> np.ndarray:
        return self.coordinates(self.model.return_map(self.lift(z)))
