"""The RF-Visual occupancy distribution (paper Sec. IV-C) and its candidate areas (Sec. V)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from fusebot.geometry import VoxelGrid
from fusebot.mapping.kernels import rf_kernel, target_kernel
from fusebot.task import TargetDescription
from fusebot.validation import InputError


@dataclass(frozen=True)
class OccupancyMap:
    """The stages of RF-Visual mapping over one grid (arrays (X, Y, Z) float32).

    Attributes:
        grid: the voxels.
        visual: C, 1 unknown / 0 observed.
        rf: R, minus the chance that a tagged item fills an unseen voxel, ``-C F`` (<= 0),
            or the positive kernel of a tagged target.
        fused: C + R = C (1 - F) (untagged target), or the positive target kernel.
        probability: the occupancy distribution; sums to 1 unless nothing is uncertain. With
            tagged items, each pile holds the share ``unexplained`` gives it.
        unexplained: for an untagged target among tagged items, the distribution the
            visual uncertainty alone gives (no tagged item's body taken out), which
            :func:`candidate_areas` clusters so that a pile RF partly explains stays a
            place to look; None where it is ``probability`` itself.
        room: the most of the target kernel's weight within the grid (the target lies on
            the table, inside the workspace) that the unseen space the tagged items leave
            unexplained holds at any one place, in [0, 1] (an order's: its roomiest
            target's); below :data:`NO_ROOM` the target fits nowhere the map leaves
            unexplained.
    """

    grid: VoxelGrid
    visual: np.ndarray
    rf: np.ndarray
    fused: np.ndarray
    probability: np.ndarray
    unexplained: np.ndarray | None = None
    room: float = 1.0


def occupancy_distribution(
    grid: VoxelGrid,
    visual: np.ndarray,
    filled: np.ndarray | None,
    target: TargetDescription,
    target_tag_m: np.ndarray | None = None,
    target_tag_covariance_m2: np.ndarray | None = None,
    keep_pile_shares: bool = False,
) -> OccupancyMap:
    """Fuse the visual uncertainty with the RF kernels and the target's size.

    Untagged target: ``P ~ (C (1 - F) * k)`` (3D FFT convolution with the target kernel),
    ``F`` the chance that another, tagged item fills a voxel
    (:class:`~fusebot.mapping.tag_bodies.TagBodyModel`; with the paper's kernels this is
    the paper's ``(C + R)+``), zero in observed voxels (the target cannot be where the
    camera saw free space or another surface): a pile whose unseen volume the tagged items
    explain gives its probability to what they leave unexplained, in it and in the other
    piles, as the paper's map does. With ``keep_pile_shares`` each pile keeps the share the
    visual uncertainty alone gives it (:func:`pile_shares_kept`): RF then moves probability
    only within a pile, unless its tagged items explain all of it (a world that always
    hides its target in its biggest pile rewards that; docs/search.md). Tagged target
    localized at ``target_tag_m``:
    a positive RF kernel there (paper Sec. IV, "Generalizing"), widened by the estimate's
    covariance and zero in observed voxels too, unless that leaves nothing (the estimate
    lies wholly in observed space: the paper's kernel alone).

    Args:
        visual: C from :class:`fusebot.mapping.visual.VisualMap`, shape ``grid.shape``.
        filled: F, (X, Y, Z) in [0, 1]: the chance that one of the other tagged items fills
            each voxel, from a :class:`~fusebot.mapping.tag_bodies.TagBodyModel`; None for
            none.
        target: the target's description.
        target_tag_m: (3,) the target's localized tag, if it is tagged and was heard.
        target_tag_covariance_m2: (3, 3) covariance of ``target_tag_m``, if known.
        keep_pile_shares: RF moves probability only within a pile (see above).
    """
    C = np.asarray(visual, dtype=np.float32)
    if C.shape != grid.shape:
        raise InputError(f"visual: expected shape {grid.shape}, got {C.shape}")
    if not np.all(np.isfinite(C)):
        raise InputError("visual: contains NaN or inf")
    from scipy.signal import fftconvolve  # here: it loads scipy.stats (0.5 s) with it

    k = target_kernel(grid.voxel_size_m, np.asarray(target.dims_m))
    unexplained = None
    F = np.zeros_like(C) if filled is None else np.asarray(filled, dtype=np.float32)
    if F.shape != C.shape or not np.all((F >= 0) & (F <= 1)):
        raise InputError(f"filled: expected shape {C.shape} with values in [0, 1]")
    R = -C * F  # the untagged target's: where the tagged items may be, it is not
    unexplained_space = C + R  # C (1 - F)
    spread_unexplained = fftconvolve(unexplained_space, k, mode="same")
    inside = fftconvolve(np.ones_like(C), k, mode="same")  # k's weight within the grid
    room = float(np.clip((spread_unexplained / np.maximum(inside, 1e-6)).max(), 0.0, 1.0))
    if target_tag_m is not None:
        R = -rf_kernel(grid, np.asarray(target_tag_m), np.asarray(target.dims_m),
                       target_tag_covariance_m2)
        fused = R
        spread = fftconvolve(fused, k, mode="same")
        unseen = spread * (C > 0)
        spread = unseen if unseen.max() > 1e-6 * max(float(spread.max()), 1e-30) else spread
        probability = _normalized(spread)
    else:
        fused = unexplained_space
        probability = _normalized(spread_unexplained * (C > 0))
        if F.any():
            unexplained = _normalized(fftconvolve(C, k, mode="same") * (C > 0))
            if keep_pile_shares:
                probability = pile_shares_kept(probability, unexplained)
    return OccupancyMap(grid, C, R.astype(np.float32), fused.astype(np.float32), probability,
                        unexplained, room)


def order_distribution(maps: Sequence[OccupancyMap]) -> OccupancyMap:
    """The distribution of an order's remaining targets, one map per target (on one grid,
    of one visual map): the mean of their distributions, so it sums to 1 and a voxel
    holds the chance that a target drawn at random among them lies there. Eq. 1 then
    scores a mask by the mean of what it covers of each target: an item covering two
    scores as much as both together. Its ``rf``, ``fused`` and ``unexplained`` are the
    means of theirs (``unexplained`` taken as ``probability`` where a map has none). One
    map is its own order's distribution."""
    if not maps:
        raise ValueError("maps: an order has at least one target")
    if len(maps) == 1:
        return maps[0]

    def mean(arrays: list[np.ndarray]) -> np.ndarray:
        return (np.sum(arrays, axis=0) / len(arrays)).astype(np.float32)

    unexplained = None
    if any(m.unexplained is not None for m in maps):
        unexplained = mean([m.probability if m.unexplained is None else m.unexplained
                            for m in maps])
    return OccupancyMap(maps[0].grid, maps[0].visual, mean([m.rf for m in maps]),
                        mean([m.fused for m in maps]), mean([m.probability for m in maps]),
                        unexplained, max(m.room for m in maps))


#: :attr:`OccupancyMap.room` below which no target can be left where the map looks: not
#: half of its kernel's weight within the grid fits in the unseen space the tagged items
#: leave unexplained.
NO_ROOM = 0.5
#: A pile holding less than this of the fused distribution is one its tagged items explain
#: wholly (FFT round-off aside): it loses its share.
EXPLAINED_PILE = 1e-6


def pile_shares_kept(probability: np.ndarray, unexplained: np.ndarray) -> np.ndarray:
    """(X, Y, Z) float32: ``probability`` rescaled within each pile (a 26-connected region
    where ``unexplained`` is positive) so that the pile holds the share ``unexplained``
    gives it, then normalized; a pile its tagged items explain wholly (less than
    :data:`EXPLAINED_PILE` left) holds nothing."""
    labels, n = ndimage.label(unexplained > 0, structure=np.ones((3, 3, 3)))
    index = np.arange(1, n + 1)
    want = ndimage.sum_labels(unexplained, labels, index)
    have = ndimage.sum_labels(probability, labels, index)
    left = have > EXPLAINED_PILE
    scale = np.where(left, want / np.where(left, have, 1.0), 0.0)
    return _normalized(probability * np.concatenate([[0.0], scale])[labels])


def _normalized(spread: np.ndarray) -> np.ndarray:
    """``spread`` without FFT round-off below zero, scaled to sum to 1 (float32; all zeros
    stays zeros)."""
    spread = np.clip(spread, 0.0, None).astype(np.float32)
    total = float(spread.sum())
    return spread / total if total > 0 else spread


@dataclass(frozen=True)
class CandidateArea:
    """A connected region of likely target positions.

    Attributes:
        center_m: (3,) probability-weighted centroid, world.
        n_voxels: size.
        mean_probability: average probability of its voxels (the paper's choice criterion).
        total_probability: its share of the distribution.
    """

    center_m: np.ndarray
    n_voxels: int
    mean_probability: float
    total_probability: float


def candidate_areas(
    occupancy: OccupancyMap, level: float = 0.25, min_voxels: int = 2, min_share: float = 0.05
) -> list[CandidateArea]:
    """Cluster the distribution (26-connected voxels at or above ``level`` times its
    maximum) and sort the clusters by mean probability, best first (paper Sec. V).

    Two additions to the paper: a cluster holding less than ``min_share`` of the
    probability is left out while a larger one exists (a small, dense strip the scan never
    saw, at the workspace's edge, would otherwise come first); and the clusters are drawn
    on what the visual uncertainty alone leaves possible (``occupancy.unexplained``), then
    weighed by the RF-Visual probability, so a pile whose probability a tagged item's body
    lowered is still a place to look, ranked by what it still holds, rather than vanishing
    below ``level`` because of RF alone."""
    P = occupancy.probability
    if not 0.0 < level < 1.0:
        raise InputError(f"level: must be in (0, 1), got {level}")
    if P.max() <= 0:
        return []
    support = P if occupancy.unexplained is None else occupancy.unexplained
    labels, n = ndimage.label(level * support.max() <= support, structure=np.ones((3, 3, 3)))
    index = np.arange(1, n + 1)
    sizes = ndimage.sum_labels(np.ones_like(P), labels, index)
    totals = ndimage.sum_labels(P, labels, index)
    centers = occupancy.grid.centers_m()
    weighted = [ndimage.sum_labels(P * centers[..., a], labels, index) for a in range(3)]
    areas = [
        CandidateArea(
            np.array([w[i] for w in weighted]) / totals[i],
            int(sizes[i]),
            float(totals[i] / sizes[i]),
            float(totals[i]),
        )
        for i in range(n)
        if sizes[i] >= min_voxels and totals[i] > 0
    ]
    large = [a for a in areas if a.total_probability >= min_share]
    return sorted(large or areas, key=lambda a: -a.mean_probability)
