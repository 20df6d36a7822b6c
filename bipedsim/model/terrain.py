"""The ground: a plane through the world origin, tilted by the slope about the world y axis.

Walking is downhill toward +x. The same `Ground` defines the MuJoCo floor (its orientation and
friction: `bipedsim.engines.mujoco.scene`), the swing-foot height that both engines use as the impact
guard, and the directions in which step length, width and speed are measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

WORLD, GROUND = "world", "ground"
SECTION_FRAMES = (WORLD, GROUND)
"""What a state's section angles are measured from: the world's vertical and axes, or the ground's
normal and axes (the state built on level ground, then turned with the ground: `Robot.rotated`)."""


@dataclass(frozen=True)
class Ground:
    """A sloped plane.

    Attributes:
        slope: angle in rad, positive = downhill toward +x.
        friction: Coulomb friction coefficient mu of the foot contact.
    """

    slope: float
    friction: float

    @cached_property
    def normal(self) -> np.ndarray:
        """Unit normal n_W, pointing up out of the ground."""
        return np.array([math.sin(self.slope), 0.0, math.cos(self.slope)])

    @cached_property
    def forward(self) -> np.ndarray:
        """Unit vector along the ground in the walking direction (downhill)."""
        return np.array([math.cos(self.slope), 0.0, -math.sin(self.slope)])

    @cached_property
    def lateral(self) -> np.ndarray:
        """Unit vector along the ground to the walker's left (world +y)."""
        return np.array([0.0, 1.0, 0.0])

    @cached_property
    def axes(self) -> np.ndarray:
        """R_WG: the ground frame's axes (forward, lateral, normal) as columns, in the world."""
        return np.column_stack([self.forward, self.lateral, self.normal])

    def height(self, p_W: np.ndarray) -> np.ndarray:
        """Signed distance of point(s) p_W above the ground along its normal, in m."""
        return np.asarray(p_W) @ self.normal
