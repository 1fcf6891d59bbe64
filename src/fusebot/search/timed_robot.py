"""The robot as the episode talks to it: every call timed (the searcher's own compute is
the rest) and tried once more after a robot error."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

from fusebot.robot import (
    GraspCommand,
    GraspFeedback,
    RFIDReads,
    RGBDFrame,
    Robot,
    RobotError,
    RobotWrapper,
)


class EpisodeAborted(Exception):
    """The robot failed the same call twice: the episode ends with this reason."""


#: What a search's motion is for, in :attr:`EpisodeResult.motion_parts_s`.
MOTION_PARTS = ("scan", "looks", "grasps", "views_after_grasps")


class TimedRobot(RobotWrapper):
    """A :class:`~fusebot.robot.Robot` that counts the wall time spent inside its calls
    (``robot_time_s``), so the searcher's own compute is the rest, and tries a call the
    robot could not complete (:class:`~fusebot.robot.RobotError`) once more before it
    gives up (:class:`EpisodeAborted`); ``robot_errors`` counts them."""

    def __init__(self, robot: Robot) -> None:
        super().__init__(robot)
        self.robot_time_s = 0.0
        self.robot_errors = 0
        self.part = MOTION_PARTS[0]  # what the motion of the next calls is for
        self.motion_parts_s = dict.fromkeys(MOTION_PARTS, 0.0)

    @contextmanager
    def moving_for(self, part: str) -> Iterator[None]:
        """The motion of the calls inside the block is for ``part`` (of
        :data:`MOTION_PARTS`)."""
        before, self.part = self.part, part
        try:
            yield
        finally:
            self.part = before

    def searcher_clock(self) -> Callable[[], float]:
        """A clock started now: this machine's wall time since, less what the robot's
        calls took, seconds (the searcher's own compute)."""
        t0, robot_s = time.perf_counter(), self.robot_time_s
        return lambda: time.perf_counter() - t0 - (self.robot_time_s - robot_s)

    def _timed(self, call, *args):
        t0, moved_s = time.perf_counter(), self.motion_time_s
        try:
            return self._tried_twice(call, *args)
        finally:
            self.robot_time_s += time.perf_counter() - t0
            self.motion_parts_s[self.part] += self.motion_time_s - moved_s

    def _tried_twice(self, call, *args):
        """``call(*args)``, once more after a :class:`~fusebot.robot.RobotError`; a second
        one in a row ends the episode."""
        try:
            return call(*args)
        except RobotError:
            self.robot_errors += 1
        try:
            return call(*args)
        except RobotError as again:
            self.robot_errors += 1
            raise EpisodeAborted(f"robot error, twice in a row: {again}") from again

    def move_camera(self, T_world_cam: np.ndarray) -> None:
        self._timed(super().move_camera, T_world_cam)

    def capture(self) -> RGBDFrame:
        return self._timed(super().capture)

    def read_rfid(self) -> RFIDReads:
        return self._timed(super().read_rfid)

    def grasp(self, command: GraspCommand) -> GraspFeedback:
        return self._timed(super().grasp, command)
