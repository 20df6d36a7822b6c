"""Event-based stabilisation of an HZD gait (Hamed & Grizzle, IEEE T-RO 2014).

An orbit that its virtual constraints leave unstable can be stabilised without changing it: at each
footstrike the next step's end of one output (its last two Bézier coefficients, so the output ends
the step at a new value with its slope kept) moves by delta = K (x- - x-*), which vanishes on the
orbit (`controllers.hzd`'s `event_output`, `event_gains`, `x_minus`). Linearised at the orbit's
pre-impact state x-* on the section, the closed-loop return map is

    x-_{k+1} - x-* = (A + B K) (x-_k - x-*),   A = dP/dx- at delta = 0,   B = dP/d delta at x-*,

with P the return map of the rigid model and B from P with the shifted coefficients, both by central
differences. K is the discrete-time LQR gain of (A, B) with weights Q = I on the section coordinates
(rad and rad/s alike) and R = `weight`: the gain that places A + B K inside the unit circle while
keeping the update small. The nonlinear closed loop is then analysed as any return map: its fixed
point (x-* itself, to the analysis tolerance) and its eigenvalues.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from bipedsim.analysis.poincare import FixedPoint, find_fixed_point, jacobian, sorted_eigenvalues
from bipedsim.engines.hybrid import HybridModel
from bipedsim.errors import FixedPointError, InputError
from controllers.hzd import HZDController

JACOBIAN_STEP = 1e-6
"""Central-difference step of A and B: the HZD return map is curved enough that 1e-5 moves its
eigenvalues in the second decimal (models/five_link/README.md)."""


@dataclass(frozen=True)
class EventUpdate:
    """A designed event-based update and what it does to the orbit.

    Attributes:
        output: the output whose end of step moves.
        gains: K over the section coordinates, rad per rad or rad/s.
        params: the HZD parameters of the closed loop (the gait's, with the update).
        open_loop: eigenvalues of A, largest magnitude first.
        predicted: eigenvalues of A + B K.
        closed_loop: the nonlinear closed loop's fixed point and eigenvalues on the hybrid engine.
    """

    output: str
    gains: np.ndarray
    params: dict[str, Any]
    open_loop: np.ndarray
    predicted: np.ndarray
    closed_loop: FixedPoint


def _shifted(params: dict[str, Any], row: int, delta: float) -> dict[str, Any]:
    """The gait's parameters, without an update, with output `row`'s last two coefficients moved by delta."""
    bezier = np.array(params["bezier"], dtype=float)
    bezier[row, -2:] += delta
    return {**params, "bezier": bezier.tolist(), "event_output": "", "event_gains": {}}


def lqr_gain(A: np.ndarray, B: np.ndarray, weight: float) -> np.ndarray:
    """The discrete-time LQR gain K (u = K x) of x' = A x + B u with weights Q = I and R = weight I."""
    R = weight * np.eye(B.shape[1])
    X = scipy.linalg.solve_discrete_are(A, B, np.eye(A.shape[0]), R)
    return -np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A)


def design_event_update(model: HybridModel, params: dict[str, Any], output: str, weight: float = 1.0,
                        workers: int = 1) -> EventUpdate:
    """The event-based update of `output` that stabilises the HZD gait `params` (whose `x_minus` is its
    orbit's pre-impact state) on `model`, the rigid model at the analysis tolerance; see the module doc.
    `model.controller` is replaced; the Jacobians' columns are computed in `workers` processes.

    Raises:
        InputError: `output` is not one of the gait's outputs, or the gait has no x_minus.
        FixedPointError: x_minus is not a fixed point of the gait, or Newton fails on the closed loop.
    """
    robot = model.robot
    if output not in params["outputs"]:
        raise InputError(f"event-based update: expected one of the gait's outputs ({', '.join(params['outputs'])}); "
                         f"got {output!r}")
    if set(params.get("x_minus", {})) != set(robot.section_names):
        raise InputError("event-based update: the gait has no x_minus (its orbit's pre-impact state, which "
                         "`bipedsim optimize` writes) to linearise at")
    x = np.array([params["x_minus"][n] for n in robot.section_names])
    row = params["outputs"].index(output)

    def return_map(gait: dict[str, Any]):
        model.controller = HZDController(robot, gait)
        return model.return_map

    P = return_map(_shifted(params, row, 0.0))
    residual = float(np.abs(P(x) - x).max())
    if residual > 1e-6:
        raise FixedPointError(f"event-based update: the gait's x_minus is not its fixed point (|P(x) - x| = "
                              f"{residual:.1e}); design the update at the orbit")
    A = jacobian(P, x, JACOBIAN_STEP, workers)
    B = (return_map(_shifted(params, row, JACOBIAN_STEP))(x)
         - return_map(_shifted(params, row, -JACOBIAN_STEP))(x))[:, None] / (2 * JACOBIAN_STEP)
    K = lqr_gain(A, B, weight)[0]
    closed = {**params, "event_output": output, "event_gains": dict(zip(robot.section_names, map(float, K)))}
    model.controller = HZDController(robot, closed)
    fixed_point = find_fixed_point(model.return_map, x, step=JACOBIAN_STEP, neutral=robot.neutral_section_index,
                                   workers=workers)
    return EventUpdate(output, K, closed, sorted_eigenvalues(A), sorted_eigenvalues(A + np.outer(B, K)), fixed_point)
