"""Frames, cameras, workspaces and scan paths shared by the searcher and the world."""

from fusebot.geometry.camera import CameraIntrinsics, D415_640x480, points_from_depth
from fusebot.geometry.frames import check_pose, pose_look_down
from fusebot.geometry.pose_log import PoseLog
from fusebot.geometry.voxels import VoxelGrid
from fusebot.geometry.workspace import (
    OVERVIEW_HEIGHT_M,
    SCAN_HEIGHT_M,
    SCAN_INSET_M,
    Workspace,
    largest_scanned_m,
    overview_pose,
    sample_polyline,
    scan_view_poses,
    square_scan_poses,
    workspace_grid,
)

__all__ = [
    "OVERVIEW_HEIGHT_M",
    "SCAN_HEIGHT_M",
    "SCAN_INSET_M",
    "D415_640x480",
    "CameraIntrinsics",
    "PoseLog",
    "VoxelGrid",
    "Workspace",
    "check_pose",
    "largest_scanned_m",
    "overview_pose",
    "points_from_depth",
    "pose_look_down",
    "sample_polyline",
    "scan_view_poses",
    "square_scan_poses",
    "workspace_grid",
]
