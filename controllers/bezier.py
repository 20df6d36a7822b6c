"""Bézier virtual constraints (tutorial sec. 5.4, eq. 66): h_d(theta, alpha) for HZD controllers.

A gait's controlled variables follow Bézier polynomials of a phase variable theta, normalized to
s = (theta - theta_plus) / (theta_minus - theta_plus), which runs from 0 just after an impact to 1
just before the next one.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np


@dataclass(frozen=True)
class Bezier:
    """Bézier polynomials b(s) = sum_k alpha_k C(M, k) s^k (1 - s)^(M - k), one row of alpha per output."""

    alpha: np.ndarray  # (outputs, M + 1)

    @property
    def degree(self) -> int:
        return self.alpha.shape[1] - 1

    def __call__(self, s: float) -> np.ndarray:
        return self.alpha @ _basis(self.degree, s)

    def derivative(self, s: float) -> np.ndarray:
        """db/ds = M sum_k (alpha_{k+1} - alpha_k) B_{k, M-1}(s)."""
        M = self.degree
        return M * np.diff(self.alpha, axis=1) @ _basis(M - 1, s)

    def second_derivative(self, s: float) -> np.ndarray:
        M = self.degree
        if M < 2:
            return np.zeros(self.alpha.shape[0])
        return M * (M - 1) * np.diff(self.alpha, n=2, axis=1) @ _basis(M - 2, s)

    @staticmethod
    def fit(s: np.ndarray, values: np.ndarray, degree: int, end_slopes: tuple | None = None) -> "Bezier":
        """Least-squares fit of samples values (len(s), outputs) with the end points interpolated
        exactly and, if given, the end slopes db/ds at s = 0 and s = 1 (one value or row each)."""
        values = np.asarray(values, dtype=float).reshape(len(s), -1)
        basis = np.array([_basis(degree, si) for si in s])  # (samples, M + 1)
        alpha = np.zeros((values.shape[1], degree + 1))
        alpha[:, 0], alpha[:, -1] = values[np.argmin(s)], values[np.argmax(s)]
        fixed = [0, degree]
        if end_slopes is not None:
            alpha[:, 1] = alpha[:, 0] + np.asarray(end_slopes[0]) / degree  # b'(0) = M (alpha_1 - alpha_0)
            alpha[:, -2] = alpha[:, -1] - np.asarray(end_slopes[1]) / degree  # b'(1) = M (alpha_M - alpha_M-1)
            fixed = [0, 1, degree - 1, degree]
        free = [k for k in range(degree + 1) if k not in fixed]
        rhs = values - basis[:, fixed] @ alpha[:, fixed].T
        alpha[:, free] = np.linalg.lstsq(basis[:, free], rhs, rcond=None)[0].T
        return Bezier(alpha)


def _basis(M: int, s: float) -> np.ndarray:
    k = np.arange(M + 1)
    return np.array([comb(M, int(i)) for i in k]) * s ** k * (1.0 - s) ** (M - k)
