"""What the tagged items fill: the RF half of the RF-Visual map, as the chance that a tagged
item's body fills each voxel.

The map fuses it with the visual uncertainty as ``C (1 - F)``: a voxel the camera has not
seen (C = 1) may hold the target unless a tagged item fills it. For the paper's kernels,
``F = min(1, sum of the kernels)``, and ``C (1 - F)`` is exactly the paper's ``(C + R)+``
(C is 0 or 1). Two models ship, and a benchmark may hand the episode another (the negative-RF
ceiling, which knows the tagged items' true bodies):

- :class:`PaperKernels`: the paper's kernel per tag (Sec. IV-B), a Gaussian of the item's
  shortest side, peak 1, cut at its longest side, centred on the tag. Its volume grows with
  the shortest side cubed, unrelated to the item's: 6 x a small box, 16 x a toy ball.
- :class:`TagBodyKernels` (the default): what a tag's physics supports. The item's body lies
  around its tag within reach of its known dimensions, not in space the camera saw free;
  it fills its own volume (:data:`ITEM_VOLUME_SHARE` of its box), at most all of each voxel,
  and the share that lands on a seen surface is explained by what the camera saw (a seen
  item fills what lies under what is seen), so it never removes more than its volume from
  the unseen space.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from fusebot.geometry import VoxelGrid
from fusebot.mapping.kernels import MAX_TAG_STD_M, TagKernel, checked_tag, rf_certainty
from fusebot.mapping.visual import OCCUPIED, UNKNOWN
from fusebot.validation import InputError

#: The share of its bounding box an item is taken to fill: the inscribed ellipsoid's, pi / 6
#: (a box fills all of it, a ball or an egg this, a cylinder pi / 4). The tag database gives
#: only the box; on the development worlds (num-tags, seed 1) this share with seen surfaces
#: holding their items' bodies was the variant that lowered the target's probability least
#: often (benchmarks/rf_map_quality.py).
ITEM_VOLUME_SHARE = np.pi / 6


class TagBodyModel(Protocol):
    """Turns the localized tags into the chance that a tagged item fills each voxel.

    Attributes:
        name: how records name it.
        keep_pile_shares: whether the map keeps each pile's share of the distribution as
            the visual uncertainty alone gives it, so RF moves probability only within a
            pile (:func:`~fusebot.mapping.occupancy.pile_shares_kept`); False lets a pile
            its tagged items explain lose its share to the others, as the paper's map does.
    """

    name: str
    keep_pile_shares: bool

    def filled(self, grid: VoxelGrid, state: np.ndarray, tags: Sequence[TagKernel]) -> np.ndarray:
        """(X, Y, Z) float32 in [0, 1] over ``grid``, given the visual map's ``state``
        (:class:`~fusebot.mapping.visual.VisualMap`'s UNKNOWN / FREE / OCCUPIED) and the
        other tagged items (not the target)."""
        ...


@dataclass(frozen=True)
class PaperKernels:
    """The paper's RF kernels (:func:`~fusebot.mapping.kernels.rf_kernel`), summed, as a
    chance: ``min(1, -R)``. Kept as an option and an ablation row."""

    name: str = "paper"
    keep_pile_shares: bool = False

    def filled(self, grid: VoxelGrid, state: np.ndarray, tags: Sequence[TagKernel]) -> np.ndarray:
        return np.clip(-rf_certainty(grid, list(tags)), 0.0, 1.0).astype(np.float32)


@dataclass(frozen=True)
class TagBodyKernels:
    """Each tagged item fills its own volume in the unseen space around its tag.

    Per tag: a Gaussian around the estimate, of the spread whose peak-1 integral is the
    item's volume ``V`` (``volume_share`` of its bounding box; sigma = (V / (2 pi)^1.5)^(1/3)),
    widened by the estimate's covariance (each std at most
    :data:`~fusebot.mapping.kernels.MAX_TAG_STD_M`), cut at the item's longest side (plus
    two of the covariance's largest std: no point of the body lies farther from its tag)
    and zero wherever the camera saw free space, and where it saw a surface too unless
    ``fill_seen``. It is then scaled so that it fills exactly ``V`` (as voxels, at most all
    of each), or all the room in reach where that is less; an ambiguous estimate's by its
    weight. With ``fill_seen`` the share that lands on seen surfaces is explained by what
    the camera saw (a seen item fills what lies under what is seen) and removes nothing
    from the unseen space. Items fill independently: ``F = 1 - prod(1 - B_i)``.
    """

    name: str = "body"
    volume_share: float = ITEM_VOLUME_SHARE
    fill_seen: bool = True
    keep_pile_shares: bool = False

    def __post_init__(self) -> None:
        if not (np.isfinite(self.volume_share) and 0 < self.volume_share <= 1):
            raise InputError(f"volume_share: must be in (0, 1], got {self.volume_share}")

    def filled(self, grid: VoxelGrid, state: np.ndarray, tags: Sequence[TagKernel]) -> np.ndarray:
        if state.shape != grid.shape:
            raise InputError(f"state: expected shape {grid.shape}, got {state.shape}")
        empty = np.ones(grid.shape, dtype=np.float64)  # prod(1 - B_i)
        for tag in tags:
            tag = TagKernel(*tag)
            box, body = self.body(grid, state, tag)
            empty[box] *= 1.0 - body
        return (1.0 - empty).astype(np.float32)

    def body(self, grid: VoxelGrid, state: np.ndarray, tag: TagKernel,
             ) -> tuple[tuple[slice, slice, slice], np.ndarray]:
        """One tag's B over the box of voxels in its reach: (the box's index slices, B of
        the box's shape, in [0, weight], zero outside the unseen space)."""
        position, dims = checked_tag(tag.position_m, tag.dims_m, "position_m")
        volume = self.volume_share * float(np.prod(dims))
        sigma2 = (volume / (2 * np.pi) ** 1.5) ** (2 / 3)
        if tag.covariance_m2 is None:
            w, V = np.zeros(3), np.eye(3)
        else:
            w, V = np.linalg.eigh((tag.covariance_m2 + tag.covariance_m2.T) / 2)
            w = np.clip(w, 0.0, MAX_TAG_STD_M**2)
        reach = dims.max() + 2 * np.sqrt(w.max())
        box = grid.box_around(position, reach)
        offset = grid.centers_m(box) - position
        g = np.exp(-0.5 * np.sum((offset @ V) ** 2 / (sigma2 + w), axis=-1))
        unseen = state[box] == UNKNOWN
        room = unseen | (state[box] == OCCUPIED) if self.fill_seen else unseen
        g *= (np.linalg.norm(offset, axis=-1) <= reach) & room
        n_voxels = volume / grid.voxel_size_m**3
        return box, tag.weight * _fill_to(g, n_voxels) * unseen


def _fill_to(g: np.ndarray, n_voxels: float) -> np.ndarray:
    """``min(1, a g)`` with the ``a`` that makes it sum to ``n_voxels`` (all ones where
    ``g > 0`` if that is fewer): the water level of ``n_voxels`` poured into ``g``."""
    values = np.sort(g[g > 0])[::-1]
    if values.size <= n_voxels:
        return (g > 0).astype(np.float64)
    tail = np.cumsum(values[::-1])[::-1]  # tail[k] = sum of values[k:]
    k = np.arange(int(np.floor(n_voxels)) + 1)  # how many voxels are full
    a = (n_voxels - k) / tail[k]
    first = int(np.argmax(a * values[k] <= 1.0))  # k = floor(n_voxels) always qualifies
    return np.minimum(1.0, a[first] * g)
