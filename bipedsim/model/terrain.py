"""The ground: a plane through the world origin, tilted by the slope about the world y axis, and
the terrain over it (rough ground, a step up or down).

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
        terrain: heights over the plane (rough ground, a step), or None: the plane itself.
    """

    slope: float
    friction: float
    terrain: Terrain | None = None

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
        """Signed distance of point(s) p_W above the ground along its normal (above the terrain under
        them, if any), in m."""
        p_W = np.asarray(p_W)
        if self.terrain is None:
            return p_W @ self.normal
        return p_W @ self.normal - self.terrain.height_at(p_W @ self.forward, p_W @ self.lateral)

    def rise(self, p_W: np.ndarray, base_W: np.ndarray) -> float:
        """How much higher the terrain is under point p_W than under base_W, m (0 without a terrain)."""
        if self.terrain is None:
            return 0.0
        return float(self.terrain.height_at(p_W @ self.forward, p_W @ self.lateral)
                     - self.terrain.height_at(base_W @ self.forward, base_W @ self.lateral))


BEHIND_M = 1.0
"""How far the terrain reaches behind the origin (the initial stance foot), m."""
FLAT_REACH_M = 1000.0
"""How far its flat ground reaches beyond the rough patch and the step, and to either side, m."""
MAX_GRID_NODES = 4_000_000
"""Most nodes a rough patch's padded noise grid (`Terrain.noise_shape`) may have: the FFT's arrays
take tens of bytes per node."""


@dataclass(frozen=True)
class Terrain:
    """Ground height over the ground plane, along its normal, as a function of the distance s along
    `Ground.forward` and y along `Ground.lateral` (m): flat (height 0) from BEHIND_M behind the
    origin to `start_m`, then a rough patch `length_m` long (rounded up to whole grid cells) and
    2 `half_width_m` wide, then flat again for FLAT_REACH_M, plus a step of `step_height_m` whose edge
    is at `step_distance_m`.

    The rough patch is a Gaussian random field: white noise from `numpy.random.default_rng(seed)`
    on a grid of `resolution_m` filtered with a Gaussian kernel through the FFT, so that its
    autocorrelation is rms_m² exp(-r² / correlation_m²); its mean over the patch is removed and its
    RMS set to `rms_m` between the tapers, raised cosines of 2 correlation_m at both ends that take it
    smoothly to 0. Between grid nodes the height is interpolated on the triangles MuJoCo's
    heightfield uses (each cell split along its diagonal from (s, y) to (s + ds, y + dy)). Without
    roughness the step is exact: a vertical edge between two flat levels (MuJoCo boxes); on a rough
    patch it is a ramp one cell long.
    """

    rms_m: float = 0.0
    correlation_m: float = 0.1
    seed: int = 0
    start_m: float = 1.0
    length_m: float = 30.0
    resolution_m: float = 0.01
    step_height_m: float = 0.0
    step_distance_m: float = 2.0
    half_width_m: float = 1.0

    @property
    def taper_m(self) -> float:
        """Length of each of the rough patch's tapers, m."""
        return 2.0 * self.correlation_m

    @cached_property
    def shape(self) -> tuple[int, int]:
        """(rows along y, columns along s) of the rough patch's grid of nodes."""
        return (math.ceil(2.0 * self.half_width_m / self.resolution_m - 1e-9) + 1,
                math.ceil(self.length_m / self.resolution_m - 1e-9) + 1)

    @property
    def patch_end_m(self) -> float:
        """Where the rough patch ends along the walking direction, m."""
        return self.start_m + (self.shape[1] - 1) * self.resolution_m

    @property
    def end_m(self) -> float:
        """Where the terrain ends along the walking direction, m."""
        return max(self.patch_end_m if self.rms_m else self.start_m, self.step_distance_m) + FLAT_REACH_M

    @cached_property
    def spacing(self) -> tuple[float, float]:
        """(ds, dy): the grid's node spacing along s and y, m."""
        return self.resolution_m, 2.0 * self.half_width_m / (self.shape[0] - 1)

    @cached_property
    def noise_shape(self) -> tuple[int, int]:
        """Shape of the white noise the rough patch is filtered from: its grid padded by 3
        correlation lengths on every side, which keeps the FFT's wrap-around off the patch."""
        (rows, cols), (ds, dy) = self.shape, self.spacing
        return rows + 2 * math.ceil(3.0 * self.correlation_m / dy), cols + 2 * math.ceil(3.0 * self.correlation_m / ds)

    @cached_property
    def grid(self) -> np.ndarray | None:
        """Heights (m) of the rough patch's nodes, rows along y from -half_width_m, columns along s
        from start_m, with the step; None without roughness. Each is the lowest height plus a float32
        fraction of the height range, the values a MuJoCo heightfield stores."""
        if not self.rms_m:
            return None
        rows, cols = self.shape
        ds, dy = self.spacing
        noise = np.random.default_rng(self.seed).standard_normal(self.noise_shape)
        pad_y, pad_s = (noise.shape[0] - rows) // 2, (noise.shape[1] - cols) // 2
        ky = 2.0 * np.pi * np.fft.fftfreq(noise.shape[0], dy)
        ks = 2.0 * np.pi * np.fft.rfftfreq(noise.shape[1], ds)
        kernel = np.exp(-self.correlation_m ** 2 * (ky[:, None] ** 2 + ks[None, :] ** 2) / 8.0)
        field = np.fft.irfft2(np.fft.rfft2(noise) * kernel, s=noise.shape)[pad_y:pad_y + rows, pad_s:pad_s + cols]
        s = self.start_m + ds * np.arange(cols)
        taper = np.clip(np.minimum(s - self.start_m, self.patch_end_m - s) / self.taper_m, 0.0, 1.0)
        interior = field[:, taper == 1.0]
        field = (field - interior.mean()) * (self.rms_m / interior.std())
        heights = field * (0.5 - 0.5 * np.cos(np.pi * taper)) + self.step_height_m * (s >= self.step_distance_m)
        low, span = heights.min(), np.ptp(heights)
        return low + ((heights - low) / span).astype(np.float32).astype(np.float64) * span

    def on_patch(self, s: float) -> bool:
        """Whether distance s along the walking direction is on the rough patch."""
        return bool(self.rms_m) and self.start_m <= s <= self.patch_end_m

    def covers(self, s: float, y: float) -> bool:
        """Whether the terrain reaches the point (s, y)."""
        return -BEHIND_M <= s <= self.end_m and abs(y) <= (self.half_width_m if self.on_patch(s) else FLAT_REACH_M)

    def height_at(self, s, y):
        """Height (m) of the ground at (s, y), numbers or numpy arrays; beyond the grid, that of its
        nearest edge."""
        if isinstance(s, np.ndarray) or isinstance(y, np.ndarray):
            return np.vectorize(self.height_at, otypes=[float])(s, y)
        if not self.on_patch(s):
            return self.step_height_m if s >= self.step_distance_m else 0.0
        rows, cols = self.shape
        ds, dy = self.spacing
        u = min((s - self.start_m) / ds, cols - 1.0)
        v = min(max((y + self.half_width_m) / dy, 0.0), rows - 1.0)
        c, r = min(int(u), cols - 2), min(int(v), rows - 2)
        u, v = u - c, v - r
        h = self.grid
        h00, h11 = float(h[r, c]), float(h[r + 1, c + 1])
        if u >= v:
            h10 = float(h[r, c + 1])
            return h00 + u * (h10 - h00) + v * (h11 - h10)
        h01 = float(h[r + 1, c])
        return h00 + v * (h01 - h00) + u * (h11 - h01)

    def flat_pieces(self) -> list[tuple[float, float, float]]:
        """(s from, s to, height) of the flat stretches of the terrain, m (each 2 FLAT_REACH_M wide):
        before and after the rough patch, split at the step's edge."""
        stretches = [(-BEHIND_M, self.start_m), (self.patch_end_m, self.end_m)] if self.rms_m else [(-BEHIND_M, self.end_m)]
        pieces = []
        for s_from, s_to in stretches:
            edges = [s_from] + ([self.step_distance_m] if self.step_height_m and s_from < self.step_distance_m < s_to
                                else []) + [s_to]
            pieces += [(a, b, self.step_height_m if self.step_height_m and a >= self.step_distance_m else 0.0)
                       for a, b in zip(edges, edges[1:])]
        return pieces
