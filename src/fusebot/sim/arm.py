"""The simulated robot's arm as a part, for a robot made of drivers
(:class:`fusebot.drivers.parts.PartsRobot`) that talks to the world as to a real rig.

The arm's moves run the world's RF channel as :meth:`SimRobot.move_camera` does, and hand
the reads to ``on_reads`` (the air an emulated reader reports from); its pose log holds,
at every reader slot of a move, the tool pose its encoders report (where the world put
the antenna, with the arm's kinematic error), and the commanded pose at every stop.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from fusebot.geometry import PoseLog, check_pose
from fusebot.robot import GraspCommand, GraspFeedback, RFIDReads
from fusebot.sim.robot import ANTENNA_IN_CAMERA_M, SimRobot

#: Where the world mounts the wrist camera on the tool flange: 8 cm along the tool's z,
#: its optical axis along the tool's.
T_TOOL_CAM = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.08],
                       [0.0, 0.0, 0.0, 1.0]])
#: The wrist antenna's phase center in the tool frame, meters.
ANTENNA_IN_TOOL_M = T_TOOL_CAM[:3, :3] @ ANTENNA_IN_CAMERA_M + T_TOOL_CAM[:3, 3]


class SimArm:
    """The world's arm and gripper (:class:`fusebot.drivers.parts.Arm`)."""

    def __init__(self, robot: SimRobot, on_reads: Callable[[RFIDReads], None]) -> None:
        self._robot = robot
        self._on_reads = on_reads
        T = robot.camera_pose @ np.linalg.inv(T_TOOL_CAM)
        self._times, self._positions, self._rotations = [0.0], [T[:3, 3]], [T[:3, :3]]
        self._T_world_tool = T

    @property
    def motion_time_s(self) -> float:
        return self._robot.motion_time_s

    def move_tool(self, T_world_tool: np.ndarray) -> None:
        T = check_pose(T_world_tool, "T_world_tool")
        self._robot.move_camera(T @ T_TOOL_CAM)
        reads = self._robot.read_rfid()
        R = T[:3, :3]
        for t, antenna in zip(reads.timestamp_s, reads.antenna_m, strict=True):
            self._log(float(t), antenna - R @ ANTENNA_IN_TOOL_M, R)
        self._log(self.motion_time_s, T[:3, 3], R)
        self._T_world_tool = T
        self._on_reads(reads)

    def _log(self, time_s: float, position_m: np.ndarray, rotation: np.ndarray) -> None:
        if time_s > self._times[-1]:
            self._times.append(time_s)
            self._positions.append(position_m)
            self._rotations.append(rotation)

    def tool_pose(self) -> np.ndarray:
        return self._T_world_tool.copy()

    def pose_log(self) -> PoseLog:
        return PoseLog(np.array(self._times), np.array(self._positions),
                       Rotation.from_matrix(np.array(self._rotations)))

    def grasp(self, command: GraspCommand) -> GraspFeedback:
        return self._robot.grasp(command)
