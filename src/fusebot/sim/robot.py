"""The simulated robot: the MuJoCo world behind the :class:`fusebot.robot.Robot` protocol."""

from __future__ import annotations

import dataclasses
import time
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from fusebot.geometry import (
    SCAN_HEIGHT_M,
    CameraIntrinsics,
    Workspace,
    check_pose,
    pose_look_down,
)
from fusebot.robot import GraspCommand, GraspFeedback, RFIDReads, RGBDFrame
from fusebot.sim.camera import DepthNoise
from fusebot.sim.catalog import TARGET_COLORS, RFMaterial
from fusebot.sim.faults import (
    Faults,
    faulty_depth,
    faulty_reads,
    lay_metal_beside_target,
    maybe_time_out,
)
from fusebot.sim.generate import GeneratedWorld
from fusebot.sim.gripper import GraspOutcome, execute_grasp
from fusebot.sim.motion import MotionModel
from fusebot.sim.reader import DEFAULT_READER, READERS, ReaderModel, slots_along
from fusebot.sim.rf_channel import ChannelConfig, RFChannel, tag_pose_m
from fusebot.sim.scenario import Scenario
from fusebot.sim.world import SettleTolerance
from fusebot.sim.world_cache import build_world
from fusebot.task import TagDatabase, TaggedItem, TargetDescription

#: The wrist antenna's phase center in the camera frame, meters.
ANTENNA_IN_CAMERA_M = np.array([0.06, 0.0, 0.0])


class SimRobot:
    """A UR5e with a wrist D415 and a 2F-85, in MuJoCo.

    The searcher may only use the :class:`fusebot.robot.Robot` methods. Ground truth (the
    world, the grasp outcomes) is here for the benchmark and the oracle.

    Attributes:
        scenario: what was built.
        generated: the world and the camera that renders it.
        outcomes: ground truth of every grasp executed, in order.
        world_time_s: this machine's wall time spent simulating, by part: ``render``
            (RGB-D frames and their noise), ``physics`` (grasps and resettling) and ``rf``
            (the channel's reads along each move), seconds.
    """

    def __init__(
        self,
        scenario: Scenario,
        noise: DepthNoise | None = None,
        motion: MotionModel | None = None,
        tol: SettleTolerance | None = None,
        channel: ChannelConfig | None = None,
        built: GeneratedWorld | None = None,
        reader: ReaderModel | None = None,
        faults: Faults | None = None,
    ) -> None:
        """``built``: a world already generated for ``scenario``; the robot searches a fork
        of it (so one build serves every policy) instead of generating its own.
        ``reader``: the RFID reader (default: :data:`~fusebot.sim.reader.DEFAULT_READER`'s,
        the FCC hopping reader). ``faults``: what goes wrong (default: nothing).
        """
        self.scenario = scenario
        self.generated: GeneratedWorld = (
            build_world(scenario, noise=noise, tol=tol) if built is None else built.fork(noise)
        )
        self._tol = tol or SettleTolerance()
        self._motion = motion or MotionModel()
        seed = np.random.SeedSequence([scenario.seed, self.generated.attempt, 1])
        self._sensor_rng = np.random.default_rng(seed)
        rf_seed = np.random.SeedSequence([scenario.seed, self.generated.attempt, 2])
        self.channel = RFChannel(self.generated.world, channel or ChannelConfig(),
                                 np.random.default_rng(rf_seed), reader or READERS[DEFAULT_READER])
        arm_seed = np.random.SeedSequence([scenario.seed, self.generated.attempt, 4])
        self._arm_rng = np.random.default_rng(arm_seed)
        self._reads: list[RFIDReads] = []
        self._T_world_cam = pose_look_down(scenario.workspace.center_m + [0.0, 0.0, SCAN_HEIGHT_M])
        self._tool_m = self._T_world_cam[:3, 3].copy()
        self._motion_time_s = 0.0
        self._antenna_error_m = self._kinematic_error_m(self._T_world_cam)
        self.outcomes: list[GraspOutcome] = []
        self.world_time_s: dict[str, float] = defaultdict(float)
        self.faults = faults or Faults()
        fault_seed = np.random.SeedSequence([scenario.seed, self.generated.attempt, 5])
        self._fault_rng = np.random.default_rng(fault_seed)
        if self.faults.metal_beside_target:
            lay_metal_beside_target(self.generated.world, self._fault_rng, self._tol)
        self._silent, self._ghost = self._faulty_tags()

    def _faulty_tags(self) -> tuple[set[str], tuple[str, np.ndarray] | None]:
        """The EPCs the faults silence and the ghost tag with its true position."""
        world = self.generated.world
        answering = [i for i in self.channel.tagged_objects()
                     if world.objects[i].kind.rf_material is RFMaterial.TRANSPARENT]
        silent = {world.objects[i].tag.epc for i in answering[: self.faults.silent_tags]}
        rest = answering[self.faults.silent_tags :]
        ghost = None
        if self.faults.ghost_tag and rest:
            ghost = (world.objects[rest[0]].tag.epc, tag_pose_m(world, rest[0])[0])
        return silent, ghost

    @contextmanager
    def _clock(self, part: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.world_time_s[part] += time.perf_counter() - t0

    def close(self) -> None:
        self.generated.camera.close()

    def __enter__(self) -> SimRobot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the Robot protocol -------------------------------------------------------------------
    @property
    def workspace(self) -> Workspace:
        return self.scenario.workspace

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self.generated.camera.intrinsics

    @property
    def motion_time_s(self) -> float:
        return self._motion_time_s

    @property
    def camera_pose(self) -> np.ndarray:
        """(4, 4) where the camera is now (the last pose it was moved to)."""
        return self._T_world_cam.copy()

    def move_camera(self, T_world_cam: np.ndarray) -> None:
        """Move, the reader listening all along (its slots timed by the motion model)."""
        T = check_pose(T_world_cam, "T_world_cam")
        maybe_time_out(self.faults, self._fault_rng, "move_camera")
        t0, duration = self._motion_time_s, self._motion.move_s(self._tool_m, T[:3, 3])
        self._motion_time_s += duration
        pause = self._motion.move_overhead_s if duration > 0 else 0.0
        start, end = self.antenna_position_m(self._T_world_cam), self.antenna_position_m(T)
        slots = slots_along(self.channel.reader, start, end, t0, duration - pause, pause)
        error_end = self._kinematic_error_m(T)
        reported = slots.antenna_m + (self._antenna_error_m
                                      + slots.step[:, None] * (error_end - self._antenna_error_m))
        polarization = np.repeat(T[None, :3, 1], len(slots.antenna_m), axis=0)
        with self._clock("rf"):
            self._reads.append(self.channel.reads(slots, polarization, reported))
        self._T_world_cam, self._antenna_error_m = T, error_end
        self._tool_m = T[:3, 3].copy()

    def _kinematic_error_m(self, T_world_cam: np.ndarray) -> np.ndarray:
        """(3,) how far the antenna's reported position is from the truth with the arm at
        ``T_world_cam``: a position error and a small rotation of the tool (the reader's
        ``antenna_position_error_m``, ``antenna_rotation_error_rad``), drawn per stop."""
        reader = self.channel.reader
        shift = self._arm_rng.normal(scale=reader.antenna_position_error_m, size=3)
        turn = self._arm_rng.normal(scale=reader.antenna_rotation_error_rad, size=3)
        lever = T_world_cam[:3, :3] @ ANTENNA_IN_CAMERA_M
        return shift + np.cross(turn, lever)

    def read_rfid(self) -> RFIDReads:
        reads, self._reads = RFIDReads.concatenate(self._reads), []
        if self.faults.any:
            reads = faulty_reads(reads, self.faults, self._silent, self._ghost,
                                 self._fault_rng)
        return reads

    @staticmethod
    def antenna_position_m(T_world_cam: np.ndarray) -> np.ndarray:
        """(3,) world position of the wrist antenna when the camera is at ``T_world_cam``."""
        return T_world_cam[:3, :3] @ ANTENNA_IN_CAMERA_M + T_world_cam[:3, 3]

    def target_description(self) -> TargetDescription:
        """What the searcher is told about the (first) target: its size, its color and,
        if tagged, its EPC."""
        return self.target_descriptions()[0]

    def target_descriptions(self) -> list[TargetDescription]:
        """What the searcher is told about the order's targets, in order."""
        world = self.generated.world
        return [TargetDescription(tuple(float(v) for v in o.kind.dims_m),
                                  o.tag.epc if o.tag else None, TARGET_COLORS[o.order_index][0])
                for o in (world.objects[i] for i in world.target_indices)]

    def tag_database(self) -> TagDatabase:
        """The manufacturer's records of every tagged item in the scenario (EPC, kind,
        bounding box): an input to the searcher, as in the paper, not a measurement."""
        return TagDatabase(
            TaggedItem(o.tag.epc, o.kind.name, tuple(float(v) for v in o.kind.dims_m))
            for o in self.generated.world.objects
            if o.tag is not None
        )

    def capture(self) -> RGBDFrame:
        cam, T = self.generated.camera, self._T_world_cam
        with self._clock("render"):
            rgb, depth = cam.rgb(T, self._sensor_rng), cam.depth(T, self._sensor_rng)
        if self.faults.any:
            depth = faulty_depth(depth, self.faults, self._fault_rng)
        return RGBDFrame(rgb=rgb, depth_m=depth, T_world_cam=T.copy(), intrinsics=cam.intrinsics)

    def grasp(self, command: GraspCommand) -> GraspFeedback:
        maybe_time_out(self.faults, self._fault_rng, "grasp")
        t, self._tool_m = self._motion.grasp_s(self._tool_m, np.asarray(command.position_m))
        self._motion_time_s += t
        with self._clock("physics"):
            outcome = execute_grasp(self.generated.world, command, self._tol)
            if outcome.lifted and self.faults.any:
                outcome = self._lose_the_hold(outcome, np.asarray(command.position_m[:2]))
        self.outcomes.append(outcome)
        return outcome.feedback

    def _lose_the_hold(self, outcome: GraspOutcome, grasp_xy: np.ndarray) -> GraspOutcome:
        """The grasp faults: what was lifted slips back near ``grasp_xy`` (the gripper then
        holds nothing) or falls onto the table at a random place (it held it, then lost
        it); the pile settles. The outcome keeps nothing lifted."""
        world, rng, f = self.generated.world, self._fault_rng, self.faults
        slip = rng.random() < f.grasp_slip
        fall = not slip and rng.random() < f.drop_on_pile
        if not (slip or fall):
            return outcome
        ws = self.workspace
        for i in outcome.lifted:
            world.removed[i] = False
            xy = (grasp_xy + rng.normal(scale=0.02, size=2) if slip else
                  rng.uniform([ws.x_min_m + 0.1, ws.y_min_m + 0.1],
                              [ws.x_max_m - 0.1, ws.y_max_m - 0.1]))
            world.drop_over(i, xy)
        world.settle(self._tol)
        feedback = GraspFeedback(0.0, False) if slip else outcome.feedback
        return dataclasses.replace(outcome, feedback=feedback, lifted=())
