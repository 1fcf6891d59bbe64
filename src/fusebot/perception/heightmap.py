"""A top-down height map of what one RGB-D frame saw: the work-area view perception uses.

Segmentation, grasp quality and target detection all run on this orthographic grid, so a
mask is directly a set of world (x, y) columns, which the mask scores of Eq. 1 need.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from scipy import ndimage

from fusebot.geometry import check_pose
from fusebot.robot import RGBDFrame
from fusebot.validation import InputError


@dataclass(frozen=True)
class HeightMap:
    """Heights over a regular (x, y) grid in the world frame.

    Attributes:
        origin_m: (2,) world (x, y) of cell (0, 0)'s corner.
        cell_m: cell edge, meters.
        height_m: (H, W) float32 top surface height above the table, NaN where unseen;
            row i is y = origin_y + (i + 0.5) * cell, column j is x likewise.
        rgb: (H, W, 3) uint8 color of the top surface.
    """

    origin_m: tuple[float, float]
    cell_m: float
    height_m: np.ndarray
    rgb: np.ndarray

    def xy_m(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(N, 2) world (x, y) of cell centers."""
        x = self.origin_m[0] + (np.asarray(cols) + 0.5) * self.cell_m
        y = self.origin_m[1] + (np.asarray(rows) + 0.5) * self.cell_m
        return np.column_stack([x, y])

    def cell_xy_m(self) -> np.ndarray:
        """(H, W, 2) world (x, y) of every cell center."""
        rows, cols = np.indices(self.height_m.shape)
        return self.xy_m(rows.ravel(), cols.ravel()).reshape(*self.height_m.shape, 2)

    def cell_of(self, xy_m) -> tuple[int, int]:
        """(row, col) of the cell holding world (x, y), clipped to the grid."""
        col = int(
            np.clip((xy_m[0] - self.origin_m[0]) // self.cell_m, 0, self.height_m.shape[1] - 1)
        )
        row = int(
            np.clip((xy_m[1] - self.origin_m[1]) // self.cell_m, 0, self.height_m.shape[0] - 1)
        )
        return row, col


def heightmap_from_frame(
    frame: RGBDFrame, lower_xy_m: np.ndarray, upper_xy_m: np.ndarray, cell_m: float = 0.004
) -> HeightMap:
    """Project a frame's points onto a grid over [lower_xy_m, upper_xy_m] keeping the highest
    point per cell (its color from that point; of equal heights, the last pixel in row-major
    order); holes of one or two cells between seen cells (stereo dropouts) are filled
    (:func:`_fill_dropouts`), larger ones stay NaN.

    Raises:
        InputError: a non-positive ``cell_m``, a depth image that does not match the
            intrinsics, or a pose that is not one.
    """
    if not cell_m > 0:
        raise InputError(f"cell_m: must be positive, got {cell_m}")
    K = frame.intrinsics
    if frame.depth_m.shape != (K.height, K.width):
        raise InputError(f"frame.depth_m: expected shape {(K.height, K.width)}, "
                         f"got {frame.depth_m.shape}")
    T = check_pose(frame.T_world_cam, "frame.T_world_cam")
    lo, hi = np.asarray(lower_xy_m, float), np.asarray(upper_xy_m, float)
    cols, rows = np.maximum(np.ceil((hi - lo) / cell_m).astype(int), 1)
    height = np.full((rows, cols), -np.inf)
    rgb = np.zeros((rows, cols, 3), np.uint8)
    colors = frame.rgb if frame.rgb.shape[:2] == frame.depth_m.shape else None
    _project_highest(np.asarray(frame.depth_m), colors if colors is not None else rgb[:0, :0],
                     np.array([K.fx, K.fy, K.cx, K.cy]), np.ascontiguousarray(T, float),
                     float(lo[0]), float(lo[1]), float(cell_m), height, rgb)
    height = _fill_dropouts(height, rgb)
    height[~np.isfinite(height)] = np.nan
    return HeightMap((float(lo[0]), float(lo[1])), float(cell_m), height.astype(np.float32), rgb)


@numba.njit(cache=True, nogil=True)
def _fill_dropouts(height, rgb):  # pragma: no cover
    """``height`` (H, W, -inf unseen) with every unseen cell that has more than half of its
    5 x 5 neighbourhood seen given the lowest seen neighbour's height and color (in ``rgb``,
    in place): a dropout beside an edge is the shadow of the higher side on the lower, and
    the highest neighbour would stand a phantom of the higher item over the lower surface,
    where a grasp closes on air. Decided on the cells seen before any filling."""
    n_rows, n_cols = height.shape
    out = height.copy()
    for i in range(n_rows):
        for j in range(n_cols):
            if np.isfinite(height[i, j]):
                continue
            seen, low, low_i, low_j = 0, np.inf, -1, -1
            for a in range(max(0, i - 2), min(n_rows, i + 3)):
                for b in range(max(0, j - 2), min(n_cols, j + 3)):
                    h = height[a, b]
                    if np.isfinite(h):
                        seen += 1
                        if h < low:
                            low, low_i, low_j = h, a, b
            if seen > 12:
                out[i, j] = low
                rgb[i, j, :] = rgb[low_i, low_j, :]
    return out


@numba.njit(cache=True, nogil=True)
def _project_highest(depth, colors, K, T, lo_x, lo_y, cell, height, rgb):  # pragma: no cover
    """Back-project every valid pixel of ``depth`` (H, W) through the pinhole ``K`` = (fx,
    fy, cx, cy) and the (4, 4) pose ``T`` and keep, per cell of ``height`` (rows along y
    from ``lo_y``, columns along x from ``lo_x``, edge ``cell``), the highest world z
    (clipped at the table, 0) and its pixel's color from ``colors`` (H, W, 3) into ``rgb``
    (an empty ``colors``: no color). One pass, no point array (the numpy version spent
    ~30 ms a frame in ``np.maximum.at``)."""
    fx, fy, cx, cy = K[0], K[1], K[2], K[3]
    n_rows, n_cols = height.shape
    has_color = colors.shape[0] > 0
    for v in range(depth.shape[0]):
        ray_y = (v - cy) / fy
        for u in range(depth.shape[1]):
            z = depth[v, u]
            if not np.isfinite(z):
                continue
            px, py = (u - cx) / fx * z, ray_y * z
            x = T[0, 0] * px + T[0, 1] * py + T[0, 2] * z + T[0, 3]
            y = T[1, 0] * px + T[1, 1] * py + T[1, 2] * z + T[1, 3]
            w = max(T[2, 0] * px + T[2, 1] * py + T[2, 2] * z + T[2, 3], 0.0)
            col, row = int(np.floor((x - lo_x) / cell)), int(np.floor((y - lo_y) / cell))
            if 0 <= row < n_rows and 0 <= col < n_cols and w >= height[row, col]:
                height[row, col] = w
                if has_color:
                    rgb[row, col, :] = colors[v, u, :]


def top_surface(
    frames: Sequence[RGBDFrame], lower_xy_m: np.ndarray, upper_xy_m: np.ndarray,
    cell_m: float = 0.01,
) -> HeightMap:
    """The pile's top surface over a grid on [lower_xy_m, upper_xy_m]: per cell, the median
    over the frames that saw it of each frame's highest point there (one frame's noise and
    the edges it dilates into its dropouts do not carry); a cell no frame saw takes its
    nearest seen cell's height, and with nothing seen the surface is the table (0). No
    color.

    Raises:
        InputError: no frames.
    """
    if not frames:
        raise InputError("frames: need at least one frame")
    maps = [heightmap_from_frame(f, lower_xy_m, upper_xy_m, cell_m) for f in frames]
    stack = np.stack([m.height_m for m in maps])
    seen = np.isfinite(stack).any(axis=0)
    height = np.zeros(seen.shape, np.float32)
    if seen.any():
        height = np.nanmedian(np.where(seen[None], stack, 0.0), axis=0)
        nearest = ndimage.distance_transform_edt(~seen, return_distances=False,
                                                 return_indices=True)
        height = height[nearest[0], nearest[1]]
    rgb = np.zeros((*height.shape, 3), np.uint8)
    return HeightMap(maps[0].origin_m, maps[0].cell_m, height.astype(np.float32), rgb)


def update_surface(surface: HeightMap, frame: RGBDFrame) -> HeightMap:
    """``surface`` (say from :func:`top_surface`) with every cell ``frame`` saw replaced by
    what it saw there now, so an item that was lifted away no longer stands in it; cells
    the frame did not see keep their height. Same grid; no color."""
    cells = np.array(surface.height_m.shape[::-1]) - 0.5  # (W, H), clear of a rounding ceil
    upper = np.asarray(surface.origin_m) + cells * surface.cell_m
    now = heightmap_from_frame(frame, surface.origin_m, upper, surface.cell_m).height_m
    height = np.where(np.isfinite(now), now, surface.height_m).astype(np.float32)
    return HeightMap(surface.origin_m, surface.cell_m, height, surface.rgb)
