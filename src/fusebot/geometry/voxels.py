"""A regular voxel grid over an axis-aligned box: index <-> world conversions in one place."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fusebot.validation import InputError

#: The most voxels a grid may have. Every map keeps several arrays over its grid (about 8
#: bytes a voxel each), so a grid is sized before any is allocated and refused above this:
#: 10 million voxels is a 1 x 1 x 0.4 m workspace at 3.5 mm. Raise it for a machine that
#: holds more.
MAX_VOXELS = 10_000_000


@dataclass(frozen=True)
class VoxelGrid:
    """``shape`` voxels of edge ``voxel_size_m`` starting at ``origin_m``.

    Voxel (i, j, k) spans ``origin_m + [i, j, k] * voxel_size_m`` to one voxel more; arrays
    over the grid have shape ``shape`` and index order (x, y, z).
    """

    origin_m: tuple[float, float, float]
    voxel_size_m: float
    shape: tuple[int, int, int]

    def __post_init__(self) -> None:
        if not (np.isfinite(self.voxel_size_m) and self.voxel_size_m > 0):
            raise InputError(f"voxel_size_m: must be positive, got {self.voxel_size_m}")
        if len(self.shape) != 3 or min(self.shape) < 1:
            raise InputError(f"shape: expected 3 positive sizes, got {self.shape}")
        if len(self.origin_m) != 3 or not np.all(np.isfinite(self.origin_m)):
            raise InputError(f"origin_m: expected 3 finite numbers, got {self.origin_m}")
        _check_size(math.prod(float(n) for n in self.shape), self.voxel_size_m)

    @classmethod
    def covering(cls, lower_m, upper_m, voxel_size_m: float) -> VoxelGrid:
        """The grid of ``voxel_size_m`` voxels that covers the box [lower_m, upper_m]."""
        if not (np.isfinite(voxel_size_m) and voxel_size_m > 0):
            raise InputError(f"voxel_size_m: must be positive, got {voxel_size_m}")
        lo, hi = np.asarray(lower_m, float), np.asarray(upper_m, float)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise InputError("lower_m, upper_m: must be finite")
        if np.any(hi <= lo):
            raise InputError(f"upper_m {tuple(hi.tolist())} must exceed lower_m "
                             f"{tuple(lo.tolist())}")
        if voxel_size_m > float(np.min(hi - lo)):
            raise InputError(f"voxel_size_m: {voxel_size_m} m is larger than the box's "
                             f"smallest side, {float(np.min(hi - lo)):.3g} m")
        sides = np.maximum(np.ceil((hi - lo) / voxel_size_m - 1e-9), 1.0)
        _check_size(math.prod(sides.tolist()), voxel_size_m)  # before an integer overflows
        shape = sides.astype(int)
        return cls(tuple(float(v) for v in lo), float(voxel_size_m), tuple(int(n) for n in shape))

    def centers_m(self, box: tuple[slice, slice, slice] | None = None) -> np.ndarray:
        """(X, Y, Z, 3) world centers of every voxel, or of the voxels of ``box`` (index
        slices with explicit starts and stops, as :meth:`box_around` gives)."""
        box = box or tuple(slice(0, n) for n in self.shape)
        axes = [self.origin_m[a] + (np.arange(s.start, s.stop) + 0.5) * self.voxel_size_m
                for a, s in enumerate(box)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    def box_around(self, center_m: np.ndarray, radius_m: float) -> tuple[slice, slice, slice]:
        """Index slices of the voxels whose centers may lie within ``radius_m`` of the world
        point ``center_m`` (3,) (empty where the ball misses the grid)."""
        c = np.asarray(center_m, dtype=float)
        lo = np.floor((c - radius_m - self.origin_m) / self.voxel_size_m).astype(int)
        hi = np.ceil((c + radius_m - self.origin_m) / self.voxel_size_m).astype(int) + 1
        lo, hi = np.clip(lo, 0, self.shape), np.clip(hi, 0, self.shape)
        return tuple(slice(int(a), int(b)) for a, b in zip(lo, hi, strict=True))

    def indices_from_points(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) int voxel indices of (N, 3) world points and an (N,) mask of which points
        fall inside the grid."""
        idx = np.floor((np.asarray(points_m) - self.origin_m) / self.voxel_size_m).astype(int)
        inside = np.all((idx >= 0) & (idx < self.shape), axis=1)
        return idx, inside

    def points_from_indices(self, indices: np.ndarray) -> np.ndarray:
        """(N, 3) world centers of (N, 3) voxel indices."""
        return self.origin_m + (np.asarray(indices) + 0.5) * self.voxel_size_m


def _check_size(n_voxels: float, voxel_size_m: float) -> None:
    """Refuse a grid of more than :data:`MAX_VOXELS`, saying what it would have taken."""
    if n_voxels > MAX_VOXELS:
        raise InputError(
            f"voxel_size_m: {voxel_size_m:.3g} m makes {n_voxels:.3g} voxels (about "
            f"{n_voxels * 8 / 2**30:.3g} GiB per map array); at most {MAX_VOXELS:.3g} "
            f"(fusebot.geometry.voxels.MAX_VOXELS): a larger voxel, or a smaller box")
