"""The visual uncertainty map C (paper Sec. IV-A): what the wrist camera has not seen.

Each voxel is unknown, free (a camera ray passed through it before hitting a surface) or
occupied (a measured surface lies in it). ``C = 1`` for unknown (unobserved or occluded:
under the pile, outside every view), ``0`` for observed (free or surface).

Integration is *projective*: every voxel center is projected into each depth frame and
compared with the depth measured at that pixel. This is exact for the pinhole model,
vectorised over the whole grid, and makes the local update after a grasp exact: reset the
cube to unknown, re-carve it from the new frames, so the surface of an object that is now
gone turns free or unknown as the new frames say. (The paper used OctoMap; see
``docs/search.md`` for why this replaced it and what was measured.)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fusebot.geometry import VoxelGrid, check_pose
from fusebot.robot import RGBDFrame
from fusebot.validation import InputError

UNKNOWN, FREE, OCCUPIED = -1, 0, 1


class VisualMap:
    """Voxel states over ``grid`` built from RGB-D frames.

    Attributes:
        grid: the voxels mapped.
        state: (X, Y, Z) int8 array of UNKNOWN / FREE / OCCUPIED.
    """

    def __init__(self, grid: VoxelGrid) -> None:
        self.grid = grid
        self.state = np.full(grid.shape, UNKNOWN, dtype=np.int8)
        self._centers = grid.centers_m().reshape(-1, 3)

    def integrate(self, frames: Sequence[RGBDFrame], region: np.ndarray | None = None) -> None:
        """Carve ``frames`` into the map, only inside the boolean (X, Y, Z) ``region`` if
        given. Observations accumulate: a voxel once seen free or occupied stays observed,
        occupied winning where frames disagree."""
        flat = self.state.reshape(-1)
        sel = np.arange(flat.size) if region is None else np.flatnonzero(region.reshape(-1))
        centers = self._centers[sel]
        half_diag = self.grid.voxel_size_m * np.sqrt(3) / 2
        for frame in frames:
            T = check_pose(frame.T_world_cam, "frame.T_world_cam")
            depth = np.asarray(frame.depth_m, dtype=float)
            K = frame.intrinsics
            if depth.shape != (K.height, K.width):
                raise InputError(
                    f"frame.depth_m: expected {(K.height, K.width)}, got {depth.shape}"
                )
            p_cam = (centers - T[:3, 3]) @ T[:3, :3]
            z = p_cam[:, 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                u = np.floor(p_cam[:, 0] / z * K.fx + K.cx).astype(np.int64, copy=False)
                v = np.floor(p_cam[:, 1] / z * K.fy + K.cy).astype(np.int64, copy=False)
            seen = (z > 0) & (u >= 0) & (u < K.width) & (v >= 0) & (v < K.height)
            measured = np.full(len(sel), np.nan)
            measured[seen] = depth[v[seen], u[seen]]
            # Distance along the ray from the voxel center to the measured surface.
            ray_scale = np.linalg.norm(p_cam, axis=1) / np.where(z > 0, z, np.inf)
            gap = (measured - z) * ray_scale
            valid = np.isfinite(gap)
            occupied = valid & (np.abs(gap) <= half_diag)
            free = valid & (gap > half_diag)
            current = flat[sel]
            current = np.where(free & (current == UNKNOWN), FREE, current)
            current = np.where(occupied, OCCUPIED, current)
            flat[sel] = current

    def reset(self, region: np.ndarray) -> None:
        """Forget everything inside the boolean (X, Y, Z) ``region``."""
        self.state[region] = UNKNOWN

    def local_update(self, frames: Sequence[RGBDFrame], lower_m: np.ndarray,
                     upper_m: np.ndarray) -> np.ndarray:
        """Re-integrate ``frames`` inside the world box [``lower_m``, ``upper_m``] (3,) of
        voxel centers, where a grasp changed the scene (paper Sec. V: a 10 cm cube around
        the grasp point; the episode uses the removed item's footprint). Returns the box's
        boolean (X, Y, Z) mask."""
        lo, hi = np.asarray(lower_m, dtype=float), np.asarray(upper_m, dtype=float)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite([*lo, *hi])):
            raise InputError(f"lower_m, upper_m: expected 3 finite numbers each, got {lo}, {hi}")
        inside = np.all((self._centers >= lo) & (self._centers <= hi), axis=1)
        inside = inside.reshape(self.grid.shape)
        self.reset(inside)
        self.integrate(frames, inside)
        return inside

    def uncertainty(self) -> np.ndarray:
        """C: (X, Y, Z) float32, 1 where unknown, 0 where observed."""
        return (self.state == UNKNOWN).astype(np.float32)
