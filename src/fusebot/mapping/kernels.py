"""RF kernels and the target kernel (paper Sec. IV-B and IV-C), with the paper's loose
formulas made precise.

Decisions (also in ``docs/search.md``):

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
- **Localization uncertainty** (beyond the paper): a tag localized with
  covariance Sigma gets the item's kernel averaged over where the tag may be, which for
  Gaussians is a Gaussian of covariance ``d_s^2 I + Sigma`` whose peak falls by
  ``sqrt(det(d_s^2 I) / det(d_s^2 I + Sigma))``, its mask grown by two of Sigma's largest
  std. An ambiguous estimate is weighted down besides (:data:`AMBIGUOUS_WEIGHT`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from fusebot.geometry import VoxelGrid
from fusebot.validation import InputError

#: Weight of the kernel of a tag whose estimate the localizer flags as ambiguous.
AMBIGUOUS_WEIGHT = 0.5
#: Localization std beyond which a direction no longer widens a kernel, meters (a
#: direction the scan cannot see must not spread one item over the workspace).
MAX_TAG_STD_M = 0.15


class TagKernel(NamedTuple):
    """One localized tag, as the RF certainty map uses it.

    Attributes:
        position_m: (3,) estimate, world.
        dims_m: (3,) the tagged item's bounding box (from the tag database).
        covariance_m2: (3, 3) of the estimate, or None (exact).
        weight: scale of the kernel, in (0, 1].
    """

    position_m: np.ndarray
    dims_m: np.ndarray
    covariance_m2: np.ndarray | None = None
    weight: float = 1.0


def _gaussian_ball(distance_m: np.ndarray, sigma_m: float, radius_m: float) -> np.ndarray:
    return np.where(distance_m <= radius_m, np.exp(-(distance_m**2) / (2 * sigma_m**2)), 0.0)


def checked_tag(position_m, dims_m, name: str = "tag_m") -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), dims (3,)) as float arrays; InputError naming ``name`` or ``dims_m``
    unless the position is 3 finite numbers and the dims 3 positive sizes."""
    position = np.asarray(position_m, dtype=float)
    dims = np.asarray(dims_m, dtype=float)
    if position.shape != (3,) or not np.all(np.isfinite(position)):
        raise InputError(f"{name}: expected 3 finite numbers, got {position_m}")
    if dims.shape != (3,) or not np.all(dims > 0):
        raise InputError(f"dims_m: expected 3 positive sizes, got {dims_m}")
    return position, dims


def rf_kernel(grid: VoxelGrid, tag_m: np.ndarray, dims_m: np.ndarray,
              covariance_m2: np.ndarray | None = None) -> np.ndarray:
    """The RF kernel m of one tagged item over ``grid``: (X, Y, Z) float32 in [-1, 0].

    Args:
        tag_m: (3,) localized tag position, world.
        dims_m: (3,) the tagged item's bounding box (from the tag database).
        covariance_m2: (3, 3) covariance of ``tag_m``: the kernel is averaged over it (see
            the module's notes); None for the paper's kernel.
    """
    tag, dims = checked_tag(tag_m, dims_m)
    offset = grid.centers_m() - tag
    distance = np.linalg.norm(offset, axis=-1)
    if covariance_m2 is None:
        return (-_gaussian_ball(distance, dims.min(), dims.max())).astype(np.float32)
    cov = np.asarray(covariance_m2, dtype=float)
    if cov.shape != (3, 3) or not np.all(np.isfinite(cov)):
        raise InputError(f"covariance_m2: expected a finite 3 x 3 matrix, got {cov.shape}")
    w, V = np.linalg.eigh((cov + cov.T) / 2)
    w = np.clip(w, 0.0, MAX_TAG_STD_M**2)
    spread = dims.min() ** 2 + w  # eigenvalues of d_s^2 I + Sigma, on Sigma's axes
    along = offset @ V
    mahalanobis2 = np.sum(along**2 / spread, axis=-1)
    peak = np.sqrt(np.prod(dims.min() ** 2 / spread))
    inside = distance <= dims.max() + 2 * np.sqrt(w.max())
    return (-peak * np.where(inside, np.exp(-mahalanobis2 / 2), 0.0)).astype(np.float32)


def rf_certainty(grid: VoxelGrid, tags: list[TagKernel]) -> np.ndarray:
    """R = sum of the weighted RF kernels of ``tags`` (:class:`TagKernel`, or plain
    (position, dims) pairs): (X, Y, Z) float32, <= 0 (the paper's linear combination;
    Sec. IV-B)."""
    R = np.zeros(grid.shape, dtype=np.float32)
    for tag in tags:
        tag = TagKernel(*tag)
        R += tag.weight * rf_kernel(grid, tag.position_m, tag.dims_m, tag.covariance_m2)
    return R


def target_kernel(voxel_size_m: float, dims_m: np.ndarray) -> np.ndarray:
    """The target kernel k on a cube of voxels centered on the middle one: (n, n, n)
    float32 summing to 1; Gaussian of sigma d_s masked at d_l / 2 (Sec. IV-C)."""
    if not (np.isfinite(voxel_size_m) and voxel_size_m > 0):
        raise InputError(f"voxel_size_m: must be positive, got {voxel_size_m}")
    dims = np.asarray(dims_m, dtype=float)
    if dims.shape != (3,) or not np.all(dims > 0):
        raise InputError(f"dims_m: expected 3 positive sizes, got {dims_m}")
    radius = dims.max() / 2
    half = int(np.ceil(radius / voxel_size_m))
    axis = np.arange(-half, half + 1) * voxel_size_m
    d = np.linalg.norm(np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1), axis=-1)
    k = _gaussian_ball(d, dims.min(), max(radius, voxel_size_m / 2))
    return (k / k.sum()).astype(np.float32)
