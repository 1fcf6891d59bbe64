"""RF kernels and the target kernel (paper Sec. IV-B and IV-C), with the paper's loose
formulas made precise.

Decisions (also in ``docs/architecture.md``):

- **Distances, not squared distances, against lengths.** The paper writes
  ``exp(-||p - p_rfid||^2 / d_s)`` and masks ``||p - p_rfid||^2 <= d_l``, comparing m^2
  with m. We use a Gaussian of standard deviation ``d_s`` (the item's shortest bounding-box
  side) masked at distance ``d_l`` (its longest side) for the RF kernel, as the text says
  ("masked with a sphere whose radius is equal to the longest dimension"), and at
  ``d_l / 2`` for the target kernel (defined from the item's center, footnote 3).
- **Scale.** The RF kernel peaks at 1, so a voxel at a localized tag, otherwise uncertain
  (C = 1), ends at C + R = 0: the tagged item certainly occupies it. The paper's
  ``1 / sqrt(pi d_s)`` has units and no stated reference.
- **Sign.** ``R`` is the *sum* of the negative kernels. The paper's ``R = -sum m`` with
  ``m`` already negative would raise the probability near tags, the opposite of its text
  and Fig. 3(b).
- **Target kernel** sums to 1, so the convolution is a weighted average of ``C + R`` over
  the places the target's body would cover.
"""

from __future__ import annotations

import numpy as np

from fusebot.geometry import VoxelGrid


def _gaussian_ball(distance_m: np.ndarray, sigma_m: float, radius_m: float) -> np.ndarray:
    return np.where(distance_m <= radius_m, np.exp(-(distance_m**2) / (2 * sigma_m**2)), 0.0)


def rf_kernel(grid: VoxelGrid, tag_m: np.ndarray, dims_m: np.ndarray) -> np.ndarray:
    """The RF kernel m of one tagged item over ``grid``: (X, Y, Z) float32 in [-1, 0].

    Args:
        tag_m: (3,) localized tag position, world.
        dims_m: (3,) the tagged item's bounding box (from the tag database).
    """
    tag = np.asarray(tag_m, dtype=float)
    dims = np.asarray(dims_m, dtype=float)
    if tag.shape != (3,) or not np.all(np.isfinite(tag)):
        raise ValueError(f"tag_m: expected 3 finite numbers, got {tag_m}")
    if dims.shape != (3,) or not np.all(dims > 0):
        raise ValueError(f"dims_m: expected 3 positive sizes, got {dims_m}")
    distance = np.linalg.norm(grid.centers_m() - tag, axis=-1)
    return (-_gaussian_ball(distance, dims.min(), dims.max())).astype(np.float32)


def rf_certainty(grid: VoxelGrid, tags: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """R = sum of the RF kernels of ``tags`` [(position (3,), dims (3,)), ...]: (X, Y, Z)
    float32, <= 0 (the paper's linear combination; Sec. IV-B)."""
    R = np.zeros(grid.shape, dtype=np.float32)
    for tag_m, dims_m in tags:
        R += rf_kernel(grid, tag_m, dims_m)
    return R


def target_kernel(voxel_size_m: float, dims_m: np.ndarray) -> np.ndarray:
    """The target kernel k on a cube of voxels centered on the middle one: (n, n, n)
    float32 summing to 1; Gaussian of sigma d_s masked at d_l / 2 (Sec. IV-C)."""
    if not (np.isfinite(voxel_size_m) and voxel_size_m > 0):
        raise ValueError(f"voxel_size_m: must be positive, got {voxel_size_m}")
    dims = np.asarray(dims_m, dtype=float)
    if dims.shape != (3,) or not np.all(dims > 0):
        raise ValueError(f"dims_m: expected 3 positive sizes, got {dims_m}")
    radius = dims.max() / 2
    half = int(np.ceil(radius / voxel_size_m))
    axis = np.arange(-half, half + 1) * voxel_size_m
    d = np.linalg.norm(np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1), axis=-1)
    k = _gaussian_ball(d, dims.min(), max(radius, voxel_size_m / 2))
    return (k / k.sum()).astype(np.float32)
