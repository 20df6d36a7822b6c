"""Bézier virtual constraints (tutorial sec. 5.4, eq. 66): h_d(theta, alpha) for HZD controllers.

A gait's controlled variables follow Bézier polynomials of a phase variable theta, normalized to
s = (theta - theta_plus) / (theta_minus - theta_plus), which runs from 0 just after an impact to 1
just before the next one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from math import comb

import numpy as np


@dataclass(frozen=True)
class Bezier:
    """Bézier polynomials b(s) = sum_k alpha_k C(M, k) s^k (1 - s)^(M - k), one row of alpha per output."""

    alpha: np.ndarray  # (outputs, M + 1)
    _stacked: np.ndarray = field(init=False, repr=False, compare=False)
    """alpha, M diff(alpha) and M (M - 1) diff2(alpha) stacked, the derivatives' coefficients raised to
    degree M: b, db/ds and d2b/ds2 on one Bernstein basis, from one matrix product."""

    def __post_init__(self):
        M = self.degree
        first = _elevate(M * np.diff(self.alpha, axis=1))
        second = _elevate(_elevate(M * (M - 1) * np.diff(self.alpha, n=2, axis=1))) if M >= 2 else np.zeros_like(first)
        object.__setattr__(self, "_stacked", np.vstack([self.alpha, first, second]))

    @property
    def degree(self) -> int:
        return self.alpha.shape[1] - 1

    def evaluate(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(b, db/ds, d2b/ds2) at s; db/ds = M sum_k (alpha_{k+1} - alpha_k) B_{k, M-1}(s), and so on."""
        stacked = self._stacked @ _basis(self.degree, s)
        n = self.alpha.shape[0]
        return stacked[:n], stacked[n:2 * n], stacked[2 * n:]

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


def _elevate(coefficients: np.ndarray) -> np.ndarray:
    """Bernstein coefficients (rows) of degree n - 1 raised to degree n, the same polynomials:
    e_k = k / n c_(k-1) + (1 - k / n) c_k."""
    n = coefficients.shape[1]
    k = np.arange(n + 1) / n
    padded = np.pad(coefficients, ((0, 0), (1, 1)))
    return k * padded[:, :-1] + (1.0 - k) * padded[:, 1:]


def _basis(M: int, s: float) -> np.ndarray:
    """The Bernstein basis of degree M at s."""
    k, binomials = _binomials(M)
    return binomials * s ** k * (1.0 - s) ** (M - k)


@cache
def _binomials(M: int) -> tuple[np.ndarray, np.ndarray]:
    """(k, C(M, k)) for k = 0 .. M."""
    return np.arange(M + 1), np.array([comb(M, k) for k in range(M + 1)], dtype=float)
