"""Depth-based instance segmentation of the visible objects, with no learned weights.

On the work-area height map: cells on the table are background; object boundaries are
depth jumps between neighbouring cells, color edges (a jump of chromaticity, the color
with its brightness divided out, so shading does not count: touching items of one height
but two colors) and, optionally, concave creases (where two items meet, the surface folds
inward: a positive Laplacian of the smoothed height); the remaining foreground splits
into connected components, small ones dropped, and boundary cells go to the nearest
component. Replaceable: anything that maps a HeightMap to labels.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy import ndimage

from fusebot.perception.heightmap import HeightMap


class Segmenter(Protocol):
    def segment(self, heightmap: HeightMap) -> np.ndarray:
        """(H, W) int labels: 0 background, 1..n objects."""
        ...


@dataclass(frozen=True)
class DepthSegmenter:
    """Attributes (meters): ``table_m`` heights below this are the table; ``jump_m`` a
    height step between neighbours that separates objects; ``crease`` the Laplacian (per
    cell^2, of the height smoothed by one cell) above which a fold is a boundary, None for
    none; ``color_jump`` the chromaticity step (r, g, b over their sum) between neighbours
    that separates objects, 0 for depth alone; ``min_area_m2`` smaller components are
    dropped.

    The defaults are issue 17's, chosen on the views of scenes 0-5
    (``benchmarks/bench_perception.py``): with the color edge, the crease (issue 5's
    0.0035, with ``jump_m`` 0.008) split more items than it separated, and a 12 mm jump
    did better than 8."""

    table_m: float = 0.008
    jump_m: float = 0.012
    crease: float | None = None
    color_jump: float = 0.06
    min_area_m2: float = 0.0008

    def segment(self, heightmap: HeightMap) -> np.ndarray:
        h = heightmap.height_m.astype(float)
        seen = np.isfinite(h)
        filled = np.where(seen, h, 0.0)
        foreground = seen & (filled > self.table_m)
        rgb = heightmap.rgb.astype(float)
        chroma = rgb / (rgb.sum(axis=-1, keepdims=True) + 1.0)  # (H, W, 3), shading divided out
        jumps = np.zeros_like(foreground)
        for axis in (0, 1):
            step = np.abs(np.diff(filled, axis=axis)) > self.jump_m
            if self.color_jump > 0:
                step |= np.linalg.norm(np.diff(chroma, axis=axis), axis=-1) > self.color_jump
            lo = [slice(None)] * 2
            hi = [slice(None)] * 2
            lo[axis], hi[axis] = slice(None, -1), slice(1, None)
            jumps[tuple(lo)] |= step
            jumps[tuple(hi)] |= step
        core = foreground & ~jumps
        if self.crease is not None:
            core &= ndimage.laplace(ndimage.gaussian_filter(filled, 1.0)) <= self.crease
        labels, n = ndimage.label(core)
        sizes = ndimage.sum_labels(core, labels, np.arange(1, n + 1))
        keep = np.flatnonzero(sizes * heightmap.cell_m**2 >= self.min_area_m2) + 1
        relabel = np.zeros(n + 1, dtype=int)
        relabel[keep] = np.arange(1, len(keep) + 1)
        labels = relabel[labels]
        if len(keep) == 0:
            return labels
        # Boundary and small-blob cells of the foreground join the nearest component.
        _, (ri, ci) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
        return np.where(foreground, labels[ri, ci], 0)
