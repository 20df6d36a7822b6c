"""Disturbances the MuJoCo loop applies to a walk: a horizontal push on the torso or the hip.

A push is a force pulse of constant magnitude on one body (through `mjData.xfrc_applied`, at the
body's centre of mass), given as an impulse in N s over a duration, or as a force in N over it. It
starts at a phase of one step: a fraction of the step before's period after the step's footstrike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TARGETS = ("hip", "torso")
"""Where a push may act: the body of the robot's hip site or of its torso site."""


@dataclass(frozen=True)
class Push:
    """A horizontal force pulse.

    Attributes:
        step: the step it acts in (from 1: its phase is measured against the step before's period).
        phase: when it starts, as a fraction of the step before's period after the step's footstrike.
        force_N: magnitude of the force, N.
        duration_s: how long it acts, s.
        direction_deg: its direction in the world's horizontal plane, from the walking direction +x
            toward +y (0: forward, 90: to the left, 180: backward).
        target: 'hip' or 'torso'.
    """

    step: int
    phase: float
    force_N: float
    duration_s: float
    direction_deg: float
    target: str

    @property
    def impulse_Ns(self) -> float:
        return self.force_N * self.duration_s

    @property
    def force(self) -> np.ndarray:
        """The force vector in world axes, N."""
        angle = math.radians(self.direction_deg)
        return self.force_N * np.array([math.cos(angle), math.sin(angle), 0.0])

    def window(self, step_start: float, previous_period: float) -> tuple[float, float]:
        """(start, end) times of the pulse in a step that began at step_start, s."""
        start = step_start + self.phase * previous_period
        return start, start + self.duration_s
