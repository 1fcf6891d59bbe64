"""The ``Robot`` protocol: everything the searcher may see and do.

A real UR5e + RealSense + RFID reader driver, a recorded log, or the MuJoCo world in
:mod:`fusebot.sim` implement it. The searcher imports this module, never an implementation,
so nothing it receives can carry ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from fusebot.geometry import CameraIntrinsics, Workspace

#: The Robotiq 2F-85 stroke: the widest opening a grasp may ask for, in meters.
MAX_OPENING_M = 0.085


@dataclass(frozen=True)
class RGBDFrame:
    """One wrist-camera frame.

    Attributes:
        rgb: (H, W, 3) uint8 color image.
        depth_m: (H, W) float32 depth along the optical axis in meters, NaN for no return.
        T_world_cam: (4, 4) camera pose at capture (OpenCV camera frame).
        intrinsics: pinhole intrinsics shared by ``rgb`` and ``depth_m``.
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    T_world_cam: np.ndarray
    intrinsics: CameraIntrinsics


@dataclass(frozen=True)
class GraspCommand:
    """A top-down parallel-jaw grasp.

    Attributes:
        position_m: (3,) world point between the finger tips at the bottom of the approach.
        yaw_rad: rotation of the closing axis about world z (0: fingers close along world x).
        opening_m: finger opening before closing, at most :data:`MAX_OPENING_M`.
    """

    position_m: tuple[float, float, float]
    yaw_rad: float
    opening_m: float

    def __post_init__(self) -> None:
        if len(self.position_m) != 3 or not np.all(np.isfinite(self.position_m)):
            raise ValueError(f"position_m: expected 3 finite numbers, got {self.position_m}")
        if not np.isfinite(self.yaw_rad):
            raise ValueError(f"yaw_rad: must be finite, got {self.yaw_rad}")
        if not 0.0 < self.opening_m <= MAX_OPENING_M + 1e-9:
            raise ValueError(f"opening_m: must be in (0, {MAX_OPENING_M}], got {self.opening_m}")


@dataclass(frozen=True)
class GraspFeedback:
    """What the gripper reports after a grasp-and-lift, as a real Robotiq would.

    Attributes:
        finger_width_m: distance between the finger pads after closing and lifting.
        holding: whether the gripper stalled on something (object detection bit).
    """

    finger_width_m: float
    holding: bool


@runtime_checkable
class Robot(Protocol):
    """A robot with a wrist RGB-D camera, a wrist RFID antenna and a parallel-jaw gripper."""

    @property
    def workspace(self) -> Workspace:
        """The region of the table the robot searches."""
        ...

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """Intrinsics of the wrist camera."""
        ...

    def move_camera(self, T_world_cam: np.ndarray) -> None:
        """Move the wrist so the camera reaches pose ``T_world_cam`` (4, 4)."""
        ...

    def capture(self) -> RGBDFrame:
        """Take one RGB-D frame at the current wrist pose."""
        ...

    def grasp(self, command: GraspCommand) -> GraspFeedback:
        """Approach, close, lift; anything held is dropped into the bin outside the workspace."""
        ...

    @property
    def motion_time_s(self) -> float:
        """Total time the arm has spent moving since the episode began, in seconds."""
        ...
