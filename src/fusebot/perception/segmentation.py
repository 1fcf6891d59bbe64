"""Instance segmentation of the visible objects on the work-area height map.

Cells on the table are background; an edge between neighbouring cells is cut where it
separates two items; the remaining foreground splits into connected components, small
ones dropped, and cut and small-blob cells go to the nearest component. Which edges are
cut is one of two rules: a small learned model of boundaries (default; trained on the
world's labelled views, weights shipped, :mod:`fusebot.perception.edge_model`), or fixed
thresholds with no weights at all: depth jumps, color edges (a jump of chromaticity, the
color with its brightness divided out, so shading does not count: touching items of one
height but two colors) and, optionally, concave creases (where two items meet, the surface
folds inward: a positive Laplacian of the smoothed height). Replaceable: anything that
maps a HeightMap to labels.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy import ndimage

from fusebot.perception.edge_model import edge_features, load_edge_model
from fusebot.perception.heightmap import HeightMap
from fusebot.validation import InputError, check_ranges, ranged

#: The edge rules :class:`DepthSegmenter` knows.
EDGE_RULES = ("learned", "thresholds")


class Segmenter(Protocol):
    def segment(self, heightmap: HeightMap) -> np.ndarray:
        """(H, W) int labels: 0 background, 1..n objects."""
        ...


@dataclass(frozen=True)
class DepthSegmenter:
    """Attributes (meters): ``table_m`` heights below this are the table; ``edges`` the
    rule that cuts edges (:data:`EDGE_RULES`); ``min_area_m2`` smaller components are
    dropped.

    The learned rule: ``edge_probability`` the boundary probability above which an edge
    is cut (chosen on the views of scenes 0-5 with the model trained on scenes
    300-347, ``benchmarks/train_edge_model.py``); ``edge_weights`` a model of your own
    written by that script (e.g. trained on your camera's labelled views), None for the
    shipped one.

    The threshold rule: ``jump_m`` a height step between neighbours that separates
    objects; ``crease`` the Laplacian (per cell^2, of the height smoothed by one cell)
    above which a fold is a boundary, None for none; ``color_jump`` the chromaticity step
    (r, g, b over their sum) between neighbours that separates objects, 0 for depth alone.
    Its defaults were chosen on the views of scenes 0-5 (``benchmarks/bench_perception.py``):
    with the color edge, the crease (0.0035, with ``jump_m`` 0.008) split more
    items than it separated, and a 12 mm jump did better than 8."""

    table_m: float = ranged(0.008, 0.0, 0.1, unit="m")
    edges: str = "learned"
    edge_probability: float = ranged(0.2, 0.0, 1.0, low_open=True, high_open=True,
                                     why="a chance")
    edge_weights: str | None = None
    jump_m: float = ranged(0.012, 0.0, 0.2, unit="m", low_open=True)
    crease: float | None = ranged(None, 0.0, 1.0, unit="per cell^2")
    color_jump: float = ranged(0.06, 0.0, 1.0, why="a step of chromaticity")
    min_area_m2: float = ranged(0.0008, 0.0, 0.1, unit="m^2")

    def __post_init__(self) -> None:
        if self.edges not in EDGE_RULES:
            raise InputError(f"edges: {self.edges!r} is not one of {', '.join(EDGE_RULES)}")
        check_ranges(self)
        if self.edges == "learned" and self.edge_weights is not None:
            load_edge_model(self.edge_weights)  # a bad file is refused now, not mid-search

    def segment(self, heightmap: HeightMap) -> np.ndarray:
        h = heightmap.height_m.astype(float)
        seen = np.isfinite(h)
        filled = np.where(seen, h, 0.0)
        foreground = seen & (filled > self.table_m)
        cut = self._learned_cuts(heightmap) if self.edges == "learned" else self._threshold_cuts(
            filled, heightmap.rgb)
        core = foreground & ~cut
        if self.edges == "thresholds" and self.crease is not None:
            core &= ndimage.laplace(ndimage.gaussian_filter(filled, 1.0)) <= self.crease
        labels, n = ndimage.label(core)
        sizes = ndimage.sum_labels(core, labels, np.arange(1, n + 1))
        keep = np.flatnonzero(sizes * heightmap.cell_m**2 >= self.min_area_m2) + 1
        relabel = np.zeros(n + 1, dtype=int)
        relabel[keep] = np.arange(1, len(keep) + 1)
        labels = relabel[labels]
        if len(keep) == 0:
            return labels
        # Cut and small-blob cells of the foreground join the nearest component.
        _, (ri, ci) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
        return np.where(foreground, labels[ri, ci], 0)

    def _learned_cuts(self, heightmap: HeightMap) -> np.ndarray:
        """(H, W) cells on an edge the shipped model calls a boundary."""
        model = load_edge_model(self.edge_weights)
        steps = []
        for features, mask in edge_features(heightmap.height_m, heightmap.rgb, self.table_m):
            step = np.zeros_like(mask)
            step[mask] = model.probability(features[mask]) > self.edge_probability
            steps.append(step)
        return _cells_on(steps, heightmap.height_m.shape)

    def _threshold_cuts(self, filled: np.ndarray, rgb: np.ndarray) -> np.ndarray:
        """(H, W) cells on a height jump or a color edge."""
        chroma = rgb.astype(float)
        chroma /= chroma.sum(axis=-1, keepdims=True) + 1.0  # (H, W, 3), shading divided out
        steps = []
        for axis in (0, 1):
            step = np.abs(np.diff(filled, axis=axis)) > self.jump_m
            if self.color_jump > 0:
                step |= np.linalg.norm(np.diff(chroma, axis=axis), axis=-1) > self.color_jump
            steps.append(step)
        return _cells_on(steps, filled.shape)


def _cells_on(steps: list[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """(H, W) cells on either side of a cut edge; ``steps`` are the (H-1, W) edges between
    rows and the (H, W-1) edges between columns."""
    cells = np.zeros(shape, dtype=bool)
    for axis, step in enumerate(steps):
        lo = [slice(None)] * 2
        hi = [slice(None)] * 2
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        cells[tuple(lo)] |= step
        cells[tuple(hi)] |= step
    return cells
