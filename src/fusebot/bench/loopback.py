"""The world behind the real drivers, for an episode that runs their code end to end
without hardware: the world's arm (:class:`~fusebot.sim.arm.SimArm`); its camera's
renders streamed through the RealSense SDK's software device to the RealSense driver; its
RF channel reported by an LLRP reader emulator over TCP on loopback to the LLRP driver;
composed into a :class:`~fusebot.drivers.parts.PartsRobot`."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

from fusebot.drivers.llrp import LLRPReader, ReaderSettings
from fusebot.drivers.llrp_emulator import LLRPEmulator, reports_of
from fusebot.drivers.parts import CameraFrame, PartsRobot, RigCalibration
from fusebot.drivers.realsense import RealSenseCamera, SoftwareRealSense
from fusebot.geometry import CameraIntrinsics
from fusebot.robot import RobotError
from fusebot.sim.arm import ANTENNA_IN_TOOL_M, T_TOOL_CAM, SimArm
from fusebot.sim.robot import SimRobot

#: How often a render is streamed again before the driver is given up on (the SDK's
#: syncer may hold a stream's first frame back until it knows what to match it with).
_PUSHES = 3


class WorldThroughRealSense:
    """The world's camera through the SDK (a :class:`~fusebot.drivers.parts.Camera`):
    each capture renders the world, streams the images through a software device, and
    returns the frame the RealSense driver took from it."""

    def __init__(self, robot: SimRobot, camera: RealSenseCamera, device: SoftwareRealSense):
        self._robot, self._camera, self._device = robot, camera, device

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._camera.intrinsics

    def capture(self) -> CameraFrame:
        frame = self._robot.capture()
        for _ in range(_PUSHES):
            self._device.push(frame.rgb, frame.depth_m)
            taken = self._camera.frames(0.5)
            if taken is not None:
                return taken
        raise RobotError("realsense: the software device's frame did not come through")


@contextmanager
def loopback_robot(robot: SimRobot, record_to: Path | None = None,
                   depth_scale_m: float = 0.001) -> Iterator[PartsRobot]:
    """``robot``'s world as a rig of drivers; the emulator, the reader's connection and the
    camera close on exit. ``record_to``: a ``.db3`` file the camera's frames are recorded
    to; ``depth_scale_m``: the camera's depth unit (the D400's default 1 mm; it can be set
    down to 0.1 mm and finer). The rig's calibration is the world's own mount (a perfect
    hand-eye calibration)."""
    channels = robot.channel.reader.frequencies_hz
    with ExitStack() as stack:
        emulator = stack.enter_context(LLRPEmulator(channels_hz=channels))
        host, port = emulator.address
        reader = stack.enter_context(LLRPReader(ReaderSettings(host, port, channels_hz=channels)))
        device = SoftwareRealSense(robot.intrinsics, depth_scale_m=depth_scale_m)
        camera = stack.enter_context(RealSenseCamera(software=device, record_to=record_to))
        arm = SimArm(robot, lambda reads: emulator.emit(reports_of(reads, channels)))
        calibration = RigCalibration(T_TOOL_CAM, ANTENNA_IN_TOOL_M)
        yield PartsRobot(arm, WorldThroughRealSense(robot, camera, device), reader,
                         robot.workspace, calibration)
