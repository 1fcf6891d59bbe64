"""A :class:`~fusebot.robot.Robot` made of parts: an arm with its gripper, a wrist camera and
an RFID reader, each a driver of its own, and the rig's calibration that ties them.

The searcher runs on it unchanged. The parts meet here: the camera's pose at a frame is
the arm's tool pose composed with the hand-eye transform, and each read's antenna
position is the arm's pose log at the read's time (on the arm's clock: the reader's
timestamps plus ``clock_offset_s``) composed with the antenna's offset on the tool.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from fusebot.geometry import CameraIntrinsics, PoseLog, Workspace, check_pose
from fusebot.robot import GraspCommand, GraspFeedback, RFIDReads, RGBDFrame
from fusebot.validation import InputError

log = logging.getLogger(__name__)


@runtime_checkable
class Arm(Protocol):
    """An arm with a parallel-jaw gripper, in the world frame (the table's, z up)."""

    def move_tool(self, T_world_tool: np.ndarray) -> None:
        """Move the tool flange to the (4, 4) pose ``T_world_tool`` and stop there."""
        ...

    def tool_pose(self) -> np.ndarray:
        """(4, 4) the tool's measured pose now."""
        ...

    def pose_log(self) -> PoseLog:
        """The tool's measured poses over time on the arm's clock (positions and
        orientations), since the arm was started."""
        ...

    def grasp(self, command: GraspCommand) -> GraspFeedback:
        """Approach ``command`` from above, open to its opening, close, lift, and drop what
        is held in the bin; report the finger gap after the lift and whether the gripper
        holds something (its object-detection bit)."""
        ...

    @property
    def motion_time_s(self) -> float:
        """Time the arm has spent moving since it was started, seconds."""
        ...


@dataclass(frozen=True)
class CameraFrame:
    """One colour frame with its aligned depth.

    Attributes:
        rgb: (H, W, 3) uint8 colour.
        depth_m: (H, W) float32 depth along the optical axis, meters; NaN for no return.
        timestamp_s: the frame's timestamp on the camera's clock, seconds.
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    timestamp_s: float


@runtime_checkable
class Camera(Protocol):
    """A wrist RGB-D camera, depth aligned to colour."""

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """Pinhole intrinsics shared by colour and aligned depth (OpenCV convention)."""
        ...

    def capture(self) -> CameraFrame:
        """A frame of the camera's view now."""
        ...


@runtime_checkable
class Reader(Protocol):
    """An RFID reader that inventories continuously
    (:class:`~fusebot.drivers.llrp.LLRPReader`)."""

    def reads(self) -> RFIDReads:
        """Every read since the last call, ``antenna_m`` unknown (NaN)."""
        ...

    def wait_quiet(self, quiet_s: float = 0.1, timeout_s: float = 5.0) -> bool:
        """Wait until the reads of the arm's last move have arrived."""
        ...


@dataclass(frozen=True)
class RigCalibration:
    """Where the sensors sit on the tool, and the clocks.

    Attributes:
        T_tool_cam: (4, 4) the camera's optical frame (OpenCV) in the tool frame (the
            hand-eye calibration).
        antenna_in_tool_m: (3,) the reader antenna's phase center in the tool frame.
        clock_offset_s: added to the reader's timestamps to put them on the arm's clock.
        quiet_s: how long the reader must be silent after a move before its reads are
            taken as complete, seconds.
    """

    T_tool_cam: np.ndarray
    antenna_in_tool_m: np.ndarray
    clock_offset_s: float = 0.0
    quiet_s: float = 0.1

    def __post_init__(self) -> None:
        check_pose(self.T_tool_cam, "T_tool_cam")
        offset = np.asarray(self.antenna_in_tool_m, float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise InputError(f"antenna_in_tool_m: expected 3 finite numbers, got {offset}")
        for name in ("clock_offset_s", "quiet_s"):
            if not np.isfinite(getattr(self, name)):
                raise InputError(f"{name}: must be finite, got {getattr(self, name)}")


class PartsRobot:
    """The :class:`~fusebot.robot.Robot` of an arm, a camera and a reader.

    Attributes:
        dropped_reads: reads whose time fell outside the arm's pose log (the reader's
            clock ahead of or behind the arm's: check ``clock_offset_s``).
    """

    def __init__(self, arm: Arm, camera: Camera, reader: Reader, workspace: Workspace,
                 calibration: RigCalibration) -> None:
        self.arm, self.camera, self.reader = arm, camera, reader
        self._workspace = workspace
        self.calibration = calibration
        self._T_cam_tool = np.linalg.inv(calibration.T_tool_cam)
        self.dropped_reads = 0

    @property
    def workspace(self) -> Workspace:
        return self._workspace

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self.camera.intrinsics

    @property
    def motion_time_s(self) -> float:
        return self.arm.motion_time_s

    def move_camera(self, T_world_cam: np.ndarray) -> None:
        self.arm.move_tool(check_pose(T_world_cam, "T_world_cam") @ self._T_cam_tool)

    def capture(self) -> RGBDFrame:
        frame = self.camera.capture()
        T_world_cam = self.arm.tool_pose() @ self.calibration.T_tool_cam
        return RGBDFrame(rgb=frame.rgb, depth_m=frame.depth_m, T_world_cam=T_world_cam,
                         intrinsics=self.camera.intrinsics)

    def read_rfid(self) -> RFIDReads:
        cal = self.calibration
        if not self.reader.wait_quiet(cal.quiet_s):
            log.warning("reader: not inventorying; reads so far are taken")
        reads = self.reader.reads()
        if not len(reads):
            return reads
        time_s = reads.timestamp_s + cal.clock_offset_s
        antenna, inside = self.arm.pose_log().antenna_at(time_s, cal.antenna_in_tool_m)
        self.dropped_reads += int((~inside).sum())
        placed = dataclasses.replace(reads, antenna_m=antenna, timestamp_s=time_s)
        return placed.select(inside)

    def grasp(self, command: GraspCommand) -> GraspFeedback:
        return self.arm.grasp(command)
