"""Pinhole camera model and back-projection of depth images."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusebot.geometry.frames import check_pose
from fusebot.validation import InputError


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of an undistorted image.

    Attributes:
        width, height: image size in pixels.
        fx, fy: focal lengths in pixels.
        cx, cy: principal point in pixels, OpenCV's convention (ROS ``CameraInfo``,
            RealSense ``rs2_intrinsics``): the top-left pixel's center is (0, 0), so a
            point at camera coordinates (x, y, z) lands on column ``fx x / z + cx`` and row
            ``fy y / z + cy``; an undistorted camera's intrinsics plug in unchanged.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def fovy_rad(self) -> float:
        """Vertical field of view in radians."""
        return 2.0 * float(np.arctan2(self.height / 2.0, self.fy))

    def matrix(self) -> np.ndarray:
        """The (3, 3) camera matrix K."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])


#: Intel RealSense D415 color/aligned-depth stream at 640 x 480 (typical factory values:
#: ~69 deg x 42 deg FOV; the depth stream is aligned to it, as the paper's pipeline does),
#: its principal point at the image's center as the simulated camera renders it.
D415_640x480 = CameraIntrinsics(width=640, height=480, fx=615.0, fy=615.0, cx=319.5, cy=239.5)


def points_from_depth(
    depth_m: np.ndarray, intrinsics: CameraIntrinsics, T_world_cam: np.ndarray
) -> np.ndarray:
    """Back-project a depth image to world points.

    Args:
        depth_m: (H, W) float depth along the optical axis in meters, NaN for no return.
        intrinsics: camera intrinsics matching ``depth_m``.
        T_world_cam: (4, 4) camera pose.

    Returns:
        (N, 3) float world points of the valid pixels, in row-major pixel order.
    """
    depth_m = np.asarray(depth_m, dtype=float)
    if depth_m.shape != (intrinsics.height, intrinsics.width):
        raise InputError(
            f"depth_m: expected shape {(intrinsics.height, intrinsics.width)}, got {depth_m.shape}"
        )
    T = check_pose(T_world_cam, "T_world_cam")
    v, u = np.nonzero(np.isfinite(depth_m))
    z = depth_m[v, u]
    x = (u - intrinsics.cx) / intrinsics.fx * z
    y = (v - intrinsics.cy) / intrinsics.fy * z
    p_cam = np.column_stack([x, y, z])
    return p_cam @ T[:3, :3].T + T[:3, 3]
