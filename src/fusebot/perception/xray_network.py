"""X-Ray's occupancy network, learned (Danielczuk et al., IROS 2020): a depth image and the
target's mask in, a 2D distribution of where the occluded target may lie out.

The network is fully convolutional in effect: every cell of a coarse grid
(:data:`COARSE_CELL_M`) is described by the heights around it, near and far, and the
target's mask, and a :class:`~fusebot.perception.perceptron.Perceptron` gives the chance
that the cell is covered by a placement of the target hidden under the heap (the label
X-Ray's code trains on). Inputs, per cell (:func:`xray_features`):

- ``near``: the heights of the :data:`NEAR` x :data:`NEAR` coarse cells around it
  (11 cm square);
- ``far``: the heights, blurred over 3 x 3 coarse cells, of a :data:`FAR` x :data:`FAR`
  lattice three coarse cells apart (29 cm square);
- ``mask``: the target's mask, its largest face lying flat, as a :data:`MASK` x
  :data:`MASK` raster of the far lattice's cells (25 cm square), and its three sides,
  shortest first (the box X-Ray is told).

Heights are above the table, meters, NaN (unseen) filled from the nearest seen cell and
clipped to :data:`MAX_HEIGHT_M`; outside the map is table. The weights shipped were trained
on development worlds (``benchmarks/train_xray_network.py``), whose targets are the suites'
kinds (5-13 cm long): a much larger target (a 21 cm notebook) lies outside what it saw,
and it then finds no place to hide it; retrain it with such targets to search for them.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy import ndimage

from fusebot.perception.heightmap import HeightMap
from fusebot.perception.perceptron import Perceptron
from fusebot.perception.weights_file import model_at
from fusebot.validation import InputError

#: The grid the network sees and answers on, meters per cell.
COARSE_CELL_M = 0.012
#: Sides, in coarse cells, of the near window, the far lattice and the mask raster.
NEAR, FAR, MASK = 9, 7, 7
#: The far lattice's step, coarse cells.
FAR_STEP = 3
#: Heights above this are clipped (the tallest pile), meters.
MAX_HEIGHT_M = 0.2
FEATURES = (
    tuple(f"near_{i}_{j}" for i in range(NEAR) for j in range(NEAR))
    + tuple(f"far_{i}_{j}" for i in range(FAR) for j in range(FAR))
    + tuple(f"mask_{i}_{j}" for i in range(MASK) for j in range(MASK))
    + ("side_short_m", "side_middle_m", "side_long_m")
)
#: The shipped weights.
DEFAULT_WEIGHTS = "weights/xray_mlp.npz"


def coarse(values: np.ndarray, cell_m: float) -> np.ndarray:
    """(h, w) ``values`` (H, W) on ``cell_m`` cells resampled to the network's grid
    (:data:`COARSE_CELL_M`, same origin, covering the map): each coarse cell the mean of
    the cells within one coarse cell of its centre (a box of ``COARSE_CELL_M / cell_m``
    cells), so 4 mm maps average 3 x 3 cells and 1 cm maps take their nearest cell."""
    if not (np.isfinite(cell_m) and 0 < cell_m <= COARSE_CELL_M):
        raise InputError(f"cell_m: must be in (0, {COARSE_CELL_M}] m, got {cell_m}")
    box = max(1, int(round(COARSE_CELL_M / cell_m)))
    smooth = ndimage.uniform_filter(np.asarray(values, float), box, mode="nearest")
    H, W = smooth.shape
    rows = _centres(H, cell_m)
    cols = _centres(W, cell_m)
    return smooth[np.ix_(rows, cols)]


def fine_index(n: int, cell_m: float) -> np.ndarray:
    """(n,) the coarse cell each of ``n`` cells of ``cell_m`` lies in, along one axis."""
    last = _coarse_count(n, cell_m) - 1
    return np.minimum(((np.arange(n) + 0.5) * cell_m // COARSE_CELL_M).astype(int), last)


def _centres(n: int, cell_m: float) -> np.ndarray:
    """The cell, of ``n`` cells of ``cell_m``, holding each coarse cell's centre."""
    m = _coarse_count(n, cell_m)
    return np.minimum(((np.arange(m) + 0.5) * COARSE_CELL_M / cell_m).astype(int), n - 1)


def _coarse_count(n: int, cell_m: float) -> int:
    """How many coarse cells cover ``n`` cells of ``cell_m`` along one axis."""
    return max(1, int(np.ceil(n * cell_m / COARSE_CELL_M - 1e-9)))


def coarse_heights(height_m: np.ndarray, cell_m: float) -> np.ndarray:
    """(h, w) heights on the network's grid (:func:`coarse`), meters, of ``height_m``
    (H, W) on ``cell_m`` cells, NaN filled from the nearest seen cell (all table if none is
    seen), clipped to [0, :data:`MAX_HEIGHT_M`]."""
    seen = np.isfinite(height_m)
    if seen.any():
        nearest = ndimage.distance_transform_edt(~seen, return_distances=False,
                                                 return_indices=True)
        height = height_m[nearest[0], nearest[1]]
    else:
        height = np.zeros(height_m.shape)
    return coarse(np.clip(height, 0.0, MAX_HEIGHT_M), cell_m)


def target_mask_raster(target_dims_m) -> np.ndarray:
    """(MASK, MASK) float: the share of each cell of the far lattice (``FAR_STEP`` coarse
    cells square) that the target's largest face, lying flat and centred, covers."""
    a, b, c = sorted(float(d) for d in target_dims_m)
    fine = 8
    u = (np.arange(MASK * fine) - MASK * fine / 2 + 0.5) * COARSE_CELL_M * FAR_STEP / fine
    inside = (np.abs(u)[:, None] <= b / 2) & (np.abs(u)[None, :] <= c / 2)
    return inside.reshape(MASK, fine, MASK, fine).mean(axis=(1, 3))


def xray_features(coarse: np.ndarray, target_dims_m) -> np.ndarray:
    """(h, w, F) features (:data:`FEATURES`) of every cell of ``coarse`` (h, w) heights."""
    h, w = coarse.shape
    r = NEAR // 2
    near = sliding_window_view(np.pad(coarse, r), (NEAR, NEAR)).reshape(h, w, -1)
    blurred = ndimage.uniform_filter(coarse, size=3, mode="constant")
    reach = FAR_STEP * (FAR // 2)
    padded = np.pad(blurred, reach)
    offsets = np.arange(FAR) * FAR_STEP
    far = np.stack([padded[i : i + h, j : j + w] for i in offsets for j in offsets], axis=-1)
    mask = np.concatenate([target_mask_raster(target_dims_m).ravel(),
                           np.sort(np.asarray(target_dims_m, float))])
    return np.concatenate([near, far, np.broadcast_to(mask, (h, w, mask.size))], axis=-1)


class XRayNetwork(Perceptron):
    """The learned network: :meth:`distribution` of a height map and the target's box."""

    features = FEATURES
    kind = "an X-Ray network"

    def coarse_probability(self, surface: HeightMap, target_dims_m) -> np.ndarray:
        """(h, w) per coarse cell, the chance it holds part of a hidden placement."""
        heights = coarse_heights(surface.height_m, surface.cell_m)
        return self.probability(xray_features(heights, target_dims_m))

    def distribution(self, surface: HeightMap, target_dims_m) -> np.ndarray:
        """(H, W) float64 over ``surface``'s cells (any cell up to a coarse one): the
        network's output, each coarse cell's value on the cells in it, scaled to sum to 1
        (all zero where the network sees nowhere to hide the target: every cell below one
        in a thousand)."""
        p = self.coarse_probability(surface, target_dims_m)
        p = np.where(p >= 1e-3, p, 0.0)
        H, W = surface.height_m.shape
        fine = p[np.ix_(fine_index(H, surface.cell_m), fine_index(W, surface.cell_m))]
        total = fine.sum()
        return fine / total if total > 0 else fine


@cache
def load_xray_network(path: str | None = None) -> XRayNetwork:
    """The network at ``path``, or the one shipped in the package for None (each loaded
    once)."""
    return model_at(XRayNetwork.load, path, DEFAULT_WEIGHTS)
