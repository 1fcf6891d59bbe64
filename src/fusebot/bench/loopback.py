"""The world behind real drivers: the simulated arm and camera, and an LLRP reader
emulator on loopback that reports the world's RF channel, composed into a
:class:`~fusebot.drivers.parts.PartsRobot` whose reader is the live LLRP driver. An
episode on it exercises the drivers' code end to end without hardware."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from fusebot.drivers.llrp import LLRPReader, ReaderSettings
from fusebot.drivers.llrp_emulator import LLRPEmulator, reports_of
from fusebot.drivers.parts import PartsRobot, RigCalibration
from fusebot.sim.arm import ANTENNA_IN_TOOL_M, T_TOOL_CAM, SimArm, SimCamera
from fusebot.sim.robot import SimRobot


@contextmanager
def loopback_robot(robot: SimRobot) -> Iterator[PartsRobot]:
    """``robot``'s world as parts, its reads over LLRP on loopback; the emulator and the
    reader's connection close on exit. The rig's calibration is the world's own mount
    (a perfect hand-eye calibration)."""
    channels = robot.channel.reader.frequencies_hz
    with LLRPEmulator(channels_hz=channels) as emulator:
        host, port = emulator.address
        arm = SimArm(robot, lambda reads: emulator.emit(reports_of(reads, channels)))
        with LLRPReader(ReaderSettings(host, port, channels_hz=channels)) as reader:
            yield PartsRobot(arm, SimCamera(robot), reader, robot.workspace,
                             RigCalibration(T_TOOL_CAM, ANTENNA_IN_TOOL_M))  # fmt: skip
