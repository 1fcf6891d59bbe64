"""A small learned model of object boundaries on a height map: is the edge between two
neighbouring cells a boundary between two items?

Each edge between a cell and its next neighbour along rows or columns is described by
:data:`FEATURES` (height, color and slope steps, see :func:`edge_features`), and a
two-layer perceptron (ReLU, ``hidden`` units) gives the probability that the two cells
belong to different items. The weights shipped with FuseBot were trained on the world's
own labelled views (``benchmarks/train_edge_model.py``); they are a NumPy ``.npz`` of
arrays (loaded with ``allow_pickle=False``), never code. CPU, no download.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from fusebot.perception.perceptron import Perceptron
from fusebot.perception.weights_file import model_at

#: What each edge is described by, in this order (heights in meters; colors as r, g, b
#: in [0, 1]; chromaticity is the color over r + g + b, so shading divides out).
FEATURES = (
    "height_step_m",  # |h(b) - h(a)|
    "wide_height_step_m",  # |h(b + 1) - h(a - 1)|: a step spread over two edges
    "chroma_step",  # |c(b) - c(a)|
    "wide_chroma_step",  # |c(b + 1) - c(a - 1)|
    "brightness_step",  # |(r + g + b)(b) - (r + g + b)(a)| / 3
    "color_step",  # |rgb(b) - rgb(a)|
    "slope_step",  # |grad h(b) - grad h(a)|, per cell
    "lower_height_m",  # min(h(a), h(b))
)
#: The shipped weights.
DEFAULT_WEIGHTS = "weights/edge_mlp.npz"


def edge_features(
    height_m: np.ndarray, rgb: np.ndarray, table_m: float
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Features of every edge of a height map.

    Args:
        height_m: (H, W) heights, NaN where unseen.
        rgb: (H, W, 3) uint8 colors.
        table_m: heights at or below this are the table.

    Returns:
        for axis 0 (edges between rows) and axis 1 (between columns): the (H-1, W, F) or
        (H, W-1, F) features and the (H-1, W) or (H, W-1) mask of edges between two seen
        cells above the table (the only ones the model was trained on).
    """
    seen = np.isfinite(height_m)
    h = np.where(seen, height_m, 0.0).astype(float)
    color = rgb.astype(float) / 255.0
    total = color.sum(axis=-1, keepdims=True)
    chroma = color / (total + 1.0 / 255.0)
    slope = np.stack(np.gradient(h), axis=-1)
    item = seen & (h > table_m)
    out = []
    for axis in (0, 1):
        wide_h, wide_chroma = _padded(h, axis), _padded(chroma, axis)
        lo_h, hi_h = _pair(h, axis)
        features = np.stack([
            _step(h, axis), _step(wide_h, axis, 3), _step(chroma, axis),
            _step(wide_chroma, axis, 3), _step(total[..., 0], axis) / 3.0,
            _step(color, axis), _step(slope, axis), np.minimum(lo_h, hi_h),
        ], axis=-1)
        lo_i, hi_i = _pair(item, axis)
        out.append((features, lo_i & hi_i))
    return out


def _pair(a: np.ndarray, axis: int, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Values of ``a`` at the cells before and after each edge along ``axis``, ``k`` apart."""
    lo = [slice(None)] * a.ndim
    hi = [slice(None)] * a.ndim
    lo[axis], hi[axis] = slice(0, a.shape[axis] - k), slice(k, None)
    return a[tuple(lo)], a[tuple(hi)]


def _padded(a: np.ndarray, axis: int) -> np.ndarray:
    """``a`` with its first and last cells along ``axis`` repeated once."""
    pad = [(0, 0)] * a.ndim
    pad[axis] = (1, 1)
    return np.pad(a, pad, mode="edge")


def _step(a: np.ndarray, axis: int, k: int = 1) -> np.ndarray:
    """|a(after) - a(before)| across each edge (the norm for vector-valued cells)."""
    lo, hi = _pair(a, axis, k)
    d = hi - lo
    return np.abs(d) if d.ndim == 2 else np.linalg.norm(d, axis=-1)


class EdgeModel(Perceptron):
    """The :class:`~fusebot.perception.perceptron.Perceptron` over :data:`FEATURES`: the
    probability that each edge separates two items."""

    features = FEATURES
    kind = "an edge model"


@cache
def load_edge_model(path: str | None = None) -> EdgeModel:
    """The edge model at ``path``, or the one shipped in the package for None (each loaded
    once)."""
    return model_at(EdgeModel.load, path, DEFAULT_WEIGHTS)
