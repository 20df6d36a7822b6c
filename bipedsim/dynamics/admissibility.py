"""Admissibility of contact wrenches, impulses and locking torques (tutorial eqs. 23-27, 34, 39, sec. 4.6).

Each condition is a `Check` with a margin that is positive when the condition holds; a model is
valid on a phase only if every margin stays positive along it (the domain of admissibility, eq. 29).
A failed check becomes a `Violation` naming the step, time, domain, quantity and margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bipedsim.model.constraints import Constraint, FrameContact, JointLock


@dataclass(frozen=True)
class Check:
    """One inequality: `quantity` has `value`, the bound is `limit`, `margin` > 0 when it holds."""

    quantity: str
    value: float
    limit: float
    margin: float


@dataclass(frozen=True)
class Violation:
    """A failed check, where and when it failed worst."""

    step: int
    time: float
    domain: str
    quantity: str
    value: float
    limit: float
    margin: float

    def __str__(self) -> str:
        return (f"step {self.step}, t = {self.time:.4f} s, {self.domain}: {self.quantity} = {self.value:.4g} "
                f"(limit {self.limit:.4g}, margin {self.margin:.3g})")


def wrench_checks(c: FrameContact, wrench: np.ndarray, mu: float, what: str = "force") -> list[Check]:
    """Unilateral contact (eq. 23), friction pyramid (eq. 25) and, for a sole or an edge, the ZMP
    conditions (eqs. 26, 34) on a contact wrench [f; m] in the contact's axes (z: the normal).
    With `what` = 'impulse' the same conditions apply to an impact's impulse (sec. 4.6)."""
    f_z = float(wrench[2])
    checks = [Check(f"{c.label}: normal {what} (eq. 23)", f_z, 0.0, f_z)]
    pyramid = mu / math.sqrt(2.0) * f_z
    for axis, row in (("x", 0), ("y", 1)):
        if row in c.rows:
            value = abs(float(wrench[row]))
            checks.append(Check(f"{c.label}: |tangential {what} {axis}| < mu/sqrt(2) normal (eq. 25)",
                                value, pyramid, pyramid - value))
    if c.support is not None:
        L_a, L_b, l_a, l_b = c.support
        if c.sole_depth:  # moment about the point of the sole below the frame: m + (d n) x f, n = z
            wrench = wrench + c.sole_depth * np.array([0.0, 0.0, 0.0, -wrench[1], wrench[0], 0.0])
        for name, row, low, high in (("m_x", 3, -l_b, l_a), ("m_y", 4, -L_a, L_b)):
            if row in c.rows:
                m = float(wrench[row])
                checks.append(Check(f"{c.label}: {name} > {low:g} normal (ZMP, eq. 26)", m, low * f_z, m - low * f_z))
                checks.append(Check(f"{c.label}: {name} < {high:g} normal (ZMP, eq. 26)", m, high * f_z, high * f_z - m))
    return checks


def lock_checks(c: JointLock, torque: float, what: str = "torque") -> list[Check]:
    """A one-sided lock (a knee against its stop) can only push one way."""
    if not c.pushes:
        return []
    value = c.pushes * float(torque)
    return [Check(f"{c.label}: locking {what} against the stop", value, 0.0, value)]


def constraint_checks(constraints: tuple[Constraint, ...], parts: list[np.ndarray], mu: float,
                      what: str = "force") -> list[Check]:
    """Checks of every constraint's multiplier (from `dynamics.split_multipliers`)."""
    checks: list[Check] = []
    for c, part in zip(constraints, parts):
        checks += lock_checks(c, part[0], "impulse" if what == "impulse" else "torque") \
            if isinstance(c, JointLock) else wrench_checks(c, part, mu, what)
    return checks


def liftoff_check(c: FrameContact, normal_speed: float) -> Check:
    """A released contact must leave the ground after an impact (sec. 4.6): normal speed > 0."""
    return Check(f"{c.label}: lift-off speed after the impact (sec. 4.6)", normal_speed, 0.0, normal_speed)


def swing_clearance(heights: np.ndarray) -> float:
    """How close a swing foot came to the ground between lift-off and footstrike, m: the lowest height
    between its first and last local maxima (a mid-swing dip: gait analysis's minimum toe clearance),
    which is its apex when it rises once and falls once. `heights` in time order, with the local
    extrema among them; the foot's own rise from lift-off and its descent to the strike, where the
    height must vanish, are left out. NaN for no samples."""
    h = np.asarray(heights, dtype=float)
    if not h.size:
        return math.nan
    interior = np.flatnonzero((h[1:-1] >= h[:-2]) & (h[1:-1] > h[2:])) + 1
    if not interior.size:
        return float(h.max())
    return float(h[interior[0]:interior[-1] + 1].min())


def clearance_check(label: str, clearance: float) -> Check:
    """The swing foot stays above the ground (the unilateral constraint h(q) > 0 of tutorial eq. 28)."""
    return Check(f"{label}: swing-foot clearance (eq. 28)", clearance, 0.0, clearance)
