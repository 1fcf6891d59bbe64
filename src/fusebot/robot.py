"""The ``Robot`` protocol: everything the searcher may see and do.

A real UR5e + RealSense + RFID reader driver, a recorded log, or the MuJoCo world in
:mod:`fusebot.sim` implement it. The searcher imports this module, never an implementation,
so nothing it receives can carry ground truth.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from fusebot.geometry import CameraIntrinsics, Workspace
from fusebot.validation import InputError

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
            raise InputError(f"position_m: expected 3 finite numbers, got {self.position_m}")
        if not np.isfinite(self.yaw_rad):
            raise InputError(f"yaw_rad: must be finite, got {self.yaw_rad}")
        if not 0.0 < self.opening_m <= MAX_OPENING_M + 1e-9:
            raise InputError(f"opening_m: must be in (0, {MAX_OPENING_M}], got {self.opening_m}")


@dataclass(frozen=True)
class GraspFeedback:
    """What the gripper reports after a grasp-and-lift, as a real Robotiq would.

    Attributes:
        finger_width_m: distance between the finger pads after closing and lifting.
        holding: whether the gripper stalled on something (object detection bit).
    """

    finger_width_m: float
    holding: bool


@dataclass(frozen=True)
class RFIDReads:
    """A batch of RFID reads, one row per read, as a reader reports them.

    Attributes:
        epc: (N,) str EPC of the tag that answered.
        antenna_m: (N, 3) world position of the reader antenna at the read.
        frequency_hz: (N,) carrier frequency of the read.
        phase_rad: (N,) backscatter phase in [0, 2 pi); grows with distance
            (theta = 4 pi f d / c + an unknown offset per channel).
        rssi_dbm: (N,) received signal strength.
        timestamp_s: (N,) reader time of each read, seconds (NaN when not reported).
        antenna_port: (N,) int reader antenna port of each read (0 when not reported);
            phase offsets are per port and channel.
    """

    epc: np.ndarray
    antenna_m: np.ndarray
    frequency_hz: np.ndarray
    phase_rad: np.ndarray
    rssi_dbm: np.ndarray
    timestamp_s: np.ndarray | None = None
    antenna_port: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.epc)
        if self.timestamp_s is None:
            object.__setattr__(self, "timestamp_s", np.full(n, np.nan))
        if self.antenna_port is None:
            object.__setattr__(self, "antenna_port", np.zeros(n, dtype=int))

    def __len__(self) -> int:
        return len(self.epc)

    def select(self, mask: np.ndarray) -> RFIDReads:
        """The reads where the boolean (N,) ``mask`` is true."""
        return RFIDReads(*(getattr(self, f)[mask] for f in _READ_FIELDS))

    @staticmethod
    def concatenate(batches: Sequence[RFIDReads]) -> RFIDReads:
        """All reads of ``batches``, in order."""
        if not batches:
            return RFIDReads.empty()
        return RFIDReads(*(np.concatenate([getattr(b, f) for b in batches]) for f in _READ_FIELDS))

    @staticmethod
    def empty() -> RFIDReads:
        return RFIDReads(np.array([], dtype=str), np.zeros((0, 3)), np.zeros(0), np.zeros(0),
                         np.zeros(0))


_READ_FIELDS = ("epc", "antenna_m", "frequency_hz", "phase_rad", "rssi_dbm", "timestamp_s",
                "antenna_port")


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

    def read_rfid(self) -> RFIDReads:
        """Every read the wrist antenna collected since the last call (the reader runs
        continuously while the arm moves)."""
        ...

    def grasp(self, command: GraspCommand) -> GraspFeedback:
        """Approach, close, lift; anything held is dropped into the bin outside the workspace."""
        ...

    @property
    def motion_time_s(self) -> float:
        """Total time the arm has spent moving since the episode began, in seconds."""
        ...


class RobotError(RuntimeError):
    """A call the robot could not complete (a driver that timed out, a lost connection);
    nothing was done, and the call may be tried again."""


class RobotWrapper:
    """A :class:`Robot` that passes every call to ``robot``; subclasses override the calls
    they watch (timing, recording)."""

    def __init__(self, robot: Robot) -> None:
        self._robot = robot

    @property
    def workspace(self) -> Workspace:
        return self._robot.workspace

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._robot.intrinsics

    @property
    def motion_time_s(self) -> float:
        return self._robot.motion_time_s

    def move_camera(self, T_world_cam: np.ndarray) -> None:
        self._robot.move_camera(T_world_cam)

    def capture(self) -> RGBDFrame:
        return self._robot.capture()

    def read_rfid(self) -> RFIDReads:
        return self._robot.read_rfid()

    def grasp(self, command: GraspCommand) -> GraspFeedback:
        return self._robot.grasp(command)
