"""The workspace on the table and the paper's square scan path above it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusebot.geometry.camera import CameraIntrinsics
from fusebot.geometry.frames import pose_look_down
from fusebot.geometry.voxels import VoxelGrid
from fusebot.validation import InputError

#: Height of the scan plane above the table, meters. Higher sees more of the workspace's
#: top (at 0.6 m the square's eight views miss a quarter of the volume above 20 cm, at
#: 0.75 m 1 %) but localizes tags worse (median 1.42 cm at 0.6 m, 1.80 cm at 0.75 m): the
#: scan stays at 0.6 m and starts with one overview from higher up (fusebot.search).
SCAN_HEIGHT_M = 0.6
#: Height of the scan's first, central view above the table, meters: it covers the middle
#: of the workspace near its top, which the square's own views miss.
OVERVIEW_HEIGHT_M = 0.75
#: The square's inset from the workspace's edges, meters, and its waypoints per side.
SCAN_INSET_M = 0.15
SCAN_PER_SIDE = 3


@dataclass(frozen=True)
class Workspace:
    """An axis-aligned box on the table, in the world frame.

    Attributes:
        x_min_m, x_max_m, y_min_m, y_max_m: extent on the table in meters.
        height_m: height above the table (z = 0) that mapping covers, in meters.
    """

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float
    height_m: float = 0.30

    @classmethod
    def centered(cls, size_x_m: float, size_y_m: float, height_m: float = 0.30) -> Workspace:
        """A workspace of the given size centered on the world origin."""
        return cls(-size_x_m / 2, size_x_m / 2, -size_y_m / 2, size_y_m / 2, height_m)

    @property
    def size_m(self) -> tuple[float, float]:
        return (self.x_max_m - self.x_min_m, self.y_max_m - self.y_min_m)

    @property
    def center_m(self) -> np.ndarray:
        """(3,) center of the workspace footprint on the table."""
        return np.array([(self.x_min_m + self.x_max_m) / 2, (self.y_min_m + self.y_max_m) / 2, 0])

    @property
    def footprint_xy_m(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """((x_min, y_min), (x_max, y_max)) of the footprint on the table, world frame."""
        return (self.x_min_m, self.y_min_m), (self.x_max_m, self.y_max_m)

    def contains_xy(self, xy_m: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """Boolean mask of which (N, 2) points lie inside the footprint shrunk by ``margin_m``."""
        xy = np.atleast_2d(xy_m)
        return (
            (xy[:, 0] >= self.x_min_m + margin_m)
            & (xy[:, 0] <= self.x_max_m - margin_m)
            & (xy[:, 1] >= self.y_min_m + margin_m)
            & (xy[:, 1] <= self.y_max_m - margin_m)
        )


def workspace_grid(workspace: Workspace, voxel_size_m: float = 0.025) -> VoxelGrid:
    """Voxels over the workspace from the table (z = 0) to its height (sized before they
    are made: :class:`~fusebot.geometry.voxels.VoxelGrid`)."""
    return VoxelGrid.covering(
        (workspace.x_min_m, workspace.y_min_m, 0.0),
        (workspace.x_max_m, workspace.y_max_m, workspace.height_m),
        voxel_size_m,
    )


def square_scan_poses(
    workspace: Workspace,
    height_m: float = SCAN_HEIGHT_M,
    inset_m: float = SCAN_INSET_M,
    per_side: int = SCAN_PER_SIDE,
) -> list[np.ndarray]:
    """The paper's scan (Sec. IV-A): a square path in a plane parallel to the table.

    The wrist camera looks straight down from ``height_m`` above the table while the
    wrist visits ``4 * (per_side - 1)`` waypoints on a rectangle inset ``inset_m`` from the
    workspace edges (a square for a square workspace), in path order.

    Returns:
        list of (4, 4) ``T_world_cam`` poses.
    """
    if per_side < 2:
        raise InputError(f"per_side: need at least 2 waypoints per side, got {per_side}")
    sx, sy = workspace.size_m
    hx, hy = max(sx / 2 - inset_m, 0.0), max(sy / 2 - inset_m, 0.0)
    cx, cy, _ = workspace.center_m
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
    ts = np.linspace(0.0, 1.0, per_side)[:-1]
    path = [a + t * (b - a) for a, b in zip(corners[:-1], corners[1:], strict=True) for t in ts]
    return [pose_look_down(np.array([cx + x, cy + y, height_m])) for x, y in path]


def overview_pose(workspace: Workspace) -> np.ndarray:
    """(4, 4) ``T_world_cam`` of the view from :data:`OVERVIEW_HEIGHT_M` above the
    workspace's center, looking down."""
    return pose_look_down(workspace.center_m + [0.0, 0.0, OVERVIEW_HEIGHT_M])


def scan_view_poses(workspace: Workspace, height_m: float = SCAN_HEIGHT_M,
                    inset_m: float = SCAN_INSET_M) -> list[np.ndarray]:
    """The scan's views, in order: the overview (:func:`overview_pose`), then the square's
    (:func:`square_scan_poses` at ``height_m``, ``inset_m`` in from the edges); (4, 4)
    ``T_world_cam`` poses looking down."""
    return [overview_pose(workspace),
            *square_scan_poses(workspace, height_m=height_m, inset_m=inset_m)]


def largest_scanned_m(intrinsics: CameraIntrinsics, height_m: float = SCAN_HEIGHT_M,
                      ) -> tuple[float, float]:
    """(x, y) sizes, meters, of the largest workspace whose table the scan's views
    (:func:`scan_view_poses`, a camera of ``intrinsics``) see whole: along each axis the
    square's ``SCAN_PER_SIDE`` views, ``SCAN_INSET_M`` in from the edges, each as wide as
    the camera sees at ``height_m``, leave no gap between them; the overview, higher, sees
    more of the middle than a view of the square would. (0, 0) if the views miss the
    edges whatever the size."""
    half = (height_m * intrinsics.width / 2 / intrinsics.fx,
            height_m * intrinsics.height / 2 / intrinsics.fy)  # the view's half-extent
    if min(half) < SCAN_INSET_M:
        return 0.0, 0.0
    return tuple(2 * ((SCAN_PER_SIDE - 1) * h + SCAN_INSET_M) for h in half)


def sample_polyline(points_m: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points every ``spacing_m`` (at most) along the polyline through ``points_m`` (K, 3),
    each segment's end included and the very first point left out: where a moving antenna
    is when it reads.

    Returns:
        (M, 3) points in path order.
    """
    pts = np.asarray(points_m, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
        raise InputError(f"points_m: expected shape (K >= 2, 3), got {pts.shape}")
    if not spacing_m > 0:
        raise InputError(f"spacing_m: must be positive, got {spacing_m}")
    out = []
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing_m)))
        out.append(a + np.linspace(1.0 / n, 1.0, n)[:, None] * (b - a))
    return np.concatenate(out)
