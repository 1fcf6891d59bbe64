"""The items over a buried tag: the extra delay its backscatter picks up through them.

An RF-transparent item slows the wave: a path through thickness ``t`` of material with
refractive index ``n`` is ``(n - 1) t`` longer, electrically, than through air. A
free-space model reads that as range; since slant paths cross more of the pile than the
vertical one, a buried tag is misplaced, mostly in height (paper Sec. IV-B localizes
through occlusions; on our piles free space puts buried tags 1.7 cm too high on average).

The camera sees the pile's top surface, not what lies inside it. So every path is charged
the length it runs under the observed surface, at an *effective* index ``n_eff``: about
``1 + (n - 1) x`` the fraction of the pile under its surface that is material rather than
air. ``n_eff`` is a property of a class of piles (cloth, plastic, cardboard, with their
voids), calibrated once on piles whose tags are known, the way a reader's cable delay is:
``benchmarks/calibrate_overburden.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from fusebot.perception import HeightMap

#: Effective refractive index under the pile's surface, calibrated by
#: ``benchmarks/calibrate_overburden.py --seed 1 --tags 80`` on piles the benchmark never
#: scores: p90 3.49 cm at 1.05 and 1.10 (median 1.26 and 0.99 cm), 4.13 cm at 1.15,
#: 6.13 cm at 1.0 (README, RF section).
EFFECTIVE_INDEX = 1.10


@dataclass(frozen=True)
class Overburden:
    """The pile's top surface and the effective index of what lies under it.

    Attributes:
        surface: top surface over the workspace, world frame, meters, no NaN (see
            :func:`fusebot.perception.top_surface`).
        effective_index: ``n_eff`` (module doc), >= 1.
        samples: heights sampled along each path from the tag up to the surface's top.
        softness_m: the inside/outside test is a logistic of (surface - path height) with
            this scale, so the excess path is smooth in the tag's position.
    """

    surface: HeightMap
    effective_index: float = EFFECTIVE_INDEX
    samples: int = 16
    softness_m: float = 0.005

    def __post_init__(self) -> None:
        if not self.effective_index >= 1.0:
            raise ValueError(f"effective_index: must be >= 1, got {self.effective_index}")
        if not np.all(np.isfinite(self.surface.height_m)):
            raise ValueError("surface: height_m must be finite everywhere (fill unseen cells)")
        if self.samples < 1:
            raise ValueError(f"samples: must be >= 1, got {self.samples}")

    @property
    def top_m(self) -> float:
        """Height of the pile's highest point, meters."""
        return float(self.surface.height_m.max())

    def _interpolate(self, grid: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear values of a (H, W) grid over the surface's cells at world x, y."""
        s = self.surface
        rows = (np.ravel(y) - s.origin_m[1]) / s.cell_m - 0.5
        cols = (np.ravel(x) - s.origin_m[0]) / s.cell_m - 0.5
        return ndimage.map_coordinates(grid, [rows, cols], order=1, mode="nearest").reshape(
            np.shape(x)
        )

    def excess_path_m(self, tag_m: np.ndarray, antenna_m: np.ndarray) -> np.ndarray:
        """(M,) one-way extra electrical length, meters, of the straight paths from (3,)
        ``tag_m`` to each of the (M, 3) ``antenna_m`` (antennas above the tag)."""
        top = self.top_m
        seg = antenna_m - tag_m
        rise = np.maximum(seg[:, 2], 1e-6)
        if top <= tag_m[2] or self.effective_index == 1.0:
            return np.zeros(len(antenna_m))
        dz = (top - tag_m[2]) / self.samples
        z = tag_m[2] + (np.arange(self.samples) + 0.5) * dz  # (K,)
        s = (z[None, :] - tag_m[2]) / rise[:, None]  # (M, K) fraction of the segment
        h = self._interpolate(self.surface.height_m, tag_m[0] + s * seg[:, 0, None],
                              tag_m[1] + s * seg[:, 1, None])  # fmt: skip
        under = 1.0 / (1.0 + np.exp(-(h - z[None, :]) / self.softness_m))
        length = under.sum(axis=1) * dz * np.linalg.norm(seg, axis=1) / rise
        return (self.effective_index - 1.0) * length
