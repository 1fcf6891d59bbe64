"""The X-Ray baseline (Danielczuk et al., IROS 2020), with its learned network or with the
quantity that network is trained to output.

X-Ray's network maps a depth image and the target's mask to a 2D occupancy distribution.
Its training labels are the Minkowski sum of the target's footprint (box aspect ratios,
in-plane rotations marginalised) with the part of the heap that can hide it.
:func:`xray_distribution` computes that label analytically from the observed surface: the
network at its best (``xray``: its training target, not a bound on the search: in
table1 the learned network used 0.82x its actions). ``xray-learned`` asks the network itself
(:class:`~fusebot.perception.xray_network.XRayNetwork`, trained on that label in our
world). X-Ray then removes the segmented object whose mask
holds the most of the distribution, without regard to grasp quality, and uses no RF.
``xray-gq`` is the same with a grasp planner's threshold: only masks whose best grasp
beats FuseBot's tau compete (the X-Ray paper plans its grasps with a grasp planner).

The heap is the observed surface standing above the table (:func:`heap_mask`), never the
voxel map's table layer. Stated fallbacks, counted in the records: with no placement of
the target fitting under the heap, looks go to the heaps (largest first) and the largest
mask is removed (largest-first, the Mechanical Search baseline X-Ray extends).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusebot.perception import HeightMap
from fusebot.perception.xray_network import XRayNetwork
from fusebot.policy.base import (
    Choice,
    SearchMaps,
    WorkAreaView,
    best_scored,
    graspable_masks,
    heap_looks,
    heap_mask,
)

#: In-plane rotations of the footprint marginalised over (a box is symmetric under pi).
N_ROTATIONS = 16
#: Looks are taken at distribution maxima at least this far apart, meters.
LOOK_SEPARATION_M = 0.15


def footprint(length_m: float, width_m: float, yaw_rad: float, cell_m: float) -> np.ndarray:
    """Boolean raster (odd square) of a length x width rectangle rotated by ``yaw_rad``,
    centered on the middle cell."""
    half = int(np.ceil(np.hypot(length_m, width_m) / 2 / cell_m))
    y, x = (np.mgrid[-half : half + 1, -half : half + 1] * cell_m).astype(float)
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    along, across = c * x + s * y, -s * x + c * y
    return (np.abs(along) <= length_m / 2) & (np.abs(across) <= width_m / 2)


def xray_distribution(surface: HeightMap, target_dims_m) -> np.ndarray:
    """(H, W) float64 distribution over ``surface``'s cells (sums to 1; all zero if no
    placement of the target fits under the heap): for each footprint of the target's box
    (each pair of its dimensions) and each of :data:`N_ROTATIONS` yaws, the cells covered by
    some placement that lies wholly under the heap, summed with equal weight."""
    from scipy.signal import fftconvolve  # here: it loads scipy.stats (0.5 s) with it

    heap = heap_mask(surface).astype(float)
    a, b, c = sorted(float(d) for d in target_dims_m)
    total = np.zeros_like(heap)
    for length, width in {(c, b), (c, a), (b, a)}:
        for yaw in np.arange(N_ROTATIONS) * np.pi / N_ROTATIONS:
            fp = footprint(length, width, yaw, surface.cell_m).astype(float)
            if fp.sum() == 0:
                fp[fp.shape[0] // 2, fp.shape[1] // 2] = 1.0
            hidden = fftconvolve(heap, fp, mode="same") > fp.sum() - 0.5  # erosion
            total += fftconvolve(hidden.astype(float), fp[::-1, ::-1], mode="same") > 0.5
    return total / total.sum() if total.sum() > 0 else total


def distribution_peaks(surface: HeightMap, dist: np.ndarray, n: int = 3) -> list[np.ndarray]:
    """Up to ``n`` (2,) world xy maxima of ``dist``, each :data:`LOOK_SEPARATION_M` from the
    others, highest first."""
    xy = surface.cell_xy_m()
    left, peaks = dist.copy(), []
    while len(peaks) < n and left.max() > 0:
        row, col = np.unravel_index(int(np.argmax(left)), left.shape)
        peaks.append(xy[row, col])
        left[np.linalg.norm(xy - xy[row, col], axis=-1) < LOOK_SEPARATION_M] = 0.0
    return peaks


#: :attr:`Choice.fallback` when no placement of the target fits under the heap in view.
NO_PLACEMENT = "no placement fits under the heap: the largest mask"


@dataclass(frozen=True)
class XRayPolicy:
    """Remove the object whose mask holds the most X-Ray distribution; look at the
    distribution's maxima over the observed top surface of the whole workspace.

    Attributes:
        target_dims_m: the target's bounding box (what X-Ray is told about it).
        tau: with a value, only masks whose best grasp beats it compete (``xray-gq``);
            None for X-Ray as published, which ignores grasp quality.
        network: the learned network that gives the distribution; None for the label it
            is trained on (:func:`xray_distribution`, a perfect network).
    """

    target_dims_m: tuple[float, float, float]
    tau: float | None = None
    name: str = "xray"
    uses_rf: bool = False
    network: XRayNetwork | None = None

    def distribution(self, surface: HeightMap) -> np.ndarray:
        """(H, W) the distribution over ``surface``'s cells (sums to 1, or all zero)."""
        if self.network is None:
            return xray_distribution(surface, self.target_dims_m)
        return self.network.distribution(surface, self.target_dims_m)

    def looks(self, maps: SearchMaps, rng: np.random.Generator) -> list[np.ndarray]:
        dist = self.distribution(maps.surface)
        return distribution_peaks(maps.surface, dist) if dist.any() else heap_looks(maps.surface)

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        grasps = graspable_masks(view)
        if not grasps:
            return None
        dist = self.distribution(view.heightmap)
        labels = [int(m) for m in np.unique(view.labels) if m != 0]
        if dist.any():
            scores, fallback = {m: float(dist[view.labels == m].sum()) for m in labels}, None
        else:
            scores = {m: float(np.count_nonzero(view.labels == m)) for m in labels}
            fallback = NO_PLACEMENT
        chosen, below_tau = best_scored(scores, grasps, self.tau)
        fallback = fallback or below_tau
        command, quality = grasps[chosen]
        return Choice(command, chosen, scores[chosen], quality, scores, fallback)
