"""An episode in 3D: a Rerun recording (``.rrd``, extra ``[rerun]``; open it with
``rerun FILE.rrd``).

:class:`RerunRecorder` writes, on the timeline ``world_time`` (the robot's motion clock,
seconds), under ``world/`` (z up, meters):

- ``camera``: each frame's pose and pinhole, with ``camera/rgb`` and ``camera/depth``;
- ``antenna_path``: where the antenna was at every RF read so far;
- ``map/occupied`` and ``map/unknown``: the visual map's voxels;
- ``map/distribution``: the occupancy distribution's most likely voxels, colored by it;
- ``tags``: each tag estimate, with its 3-std covariance ellipsoid;
- ``grasps``: every grasp, green when the gripper held something, red when not.

:class:`RecordingRobot` wraps any :class:`~fusebot.robot.Robot` and records its frames,
reads and grasps as they happen, so the searcher runs unchanged.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
from scipy.spatial.transform import Rotation

from fusebot.mapping import OccupancyMap, VisualMap
from fusebot.mapping.visual import OCCUPIED, UNKNOWN
from fusebot.rf import Localization
from fusebot.robot import GraspCommand, GraspFeedback, RFIDReads, RGBDFrame, Robot, RobotWrapper

TIMELINE = "world_time"
#: Voxels of the occupancy distribution drawn, the most likely first.
DISTRIBUTION_VOXELS = 3000


class RerunRecorder:
    """Writes a Rerun recording to ``path`` as it is logged (see the module doc)."""

    def __init__(self, path: str | Path, application_id: str = "fusebot") -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._rec = rr.RecordingStream(application_id)
        self._rec.save(self.path)
        self._rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self._antenna: list[np.ndarray] = []
        self._grasps: list[tuple[np.ndarray, bool]] = []

    def at(self, time_s: float) -> None:
        """What is logged next happens at ``time_s`` on the world's clock."""
        self._rec.set_time(TIMELINE, duration=float(time_s))

    def frame(self, frame: RGBDFrame) -> None:
        """The camera's pose, pinhole, color and depth (no return: 0)."""
        T, K = frame.T_world_cam, frame.intrinsics
        self._rec.log("world/camera", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
        self._rec.log("world/camera", rr.Pinhole(image_from_camera=K.matrix(), width=K.width,
                                                 height=K.height,
                                                 camera_xyz=rr.ViewCoordinates.RDF))
        self._rec.log("world/camera/rgb", rr.Image(frame.rgb))
        depth = np.nan_to_num(np.asarray(frame.depth_m, np.float32), nan=0.0)
        self._rec.log("world/camera/depth", rr.DepthImage(depth, meter=1.0))

    def reads(self, reads: RFIDReads) -> None:
        """The antenna's path, extended by ``reads``' antenna positions."""
        if len(reads):
            self._antenna.append(np.asarray(reads.antenna_m, float))
            path = np.concatenate(self._antenna)
            self._rec.log("world/antenna_path", rr.LineStrips3D([path], radii=0.002))

    def visual_map(self, visual: VisualMap) -> None:
        """Occupied voxels as boxes, unknown ones as points."""
        centers, half = visual.grid.centers_m(), visual.grid.voxel_size_m / 2
        occupied = centers[visual.state == OCCUPIED]
        self._rec.log("world/map/occupied", rr.Boxes3D(centers=occupied,
                                                       half_sizes=np.full_like(occupied, half),
                                                       colors=(150, 150, 150)))
        unknown = centers[visual.state == UNKNOWN]
        self._rec.log("world/map/unknown", rr.Points3D(unknown, radii=half / 3,
                                                       colors=(80, 80, 200)))

    def distribution(self, occupancy: OccupancyMap) -> None:
        """The distribution's :data:`DISTRIBUTION_VOXELS` most likely voxels, colored by
        probability (brighter: likelier)."""
        p = occupancy.probability.reshape(-1)
        top = np.argsort(p)[::-1][:DISTRIBUTION_VOXELS]
        top = top[p[top] > 0]
        if not len(top):
            return
        shade = (255 * p[top] / p[top].max()).astype(np.uint8)
        colors = np.column_stack([shade, np.full_like(shade, 64), 255 - shade])
        centers = occupancy.grid.centers_m().reshape(-1, 3)[top]
        self._rec.log("world/map/distribution", rr.Points3D(
            centers, colors=colors, radii=occupancy.grid.voxel_size_m / 2))

    def tags(self, localization: Localization) -> None:
        """Every tag estimate as a point labelled with its EPC's end, and its covariance's
        3-std ellipsoid (an unobservable direction: as wide as the search volume)."""
        found = [e for e in localization.estimates.values() if e.position_m is not None]
        if not found:
            return
        half_sizes, rotations = [], []
        for est in found:
            w, V = np.linalg.eigh(est.covariance_m2)
            if np.linalg.det(V) < 0:
                V[:, 0] = -V[:, 0]
            half_sizes.append(3 * np.sqrt(np.clip(w, 0.0, None)))
            rotations.append(rr.Quaternion(xyzw=Rotation.from_matrix(V).as_quat()))
        centers = np.array([e.position_m for e in found])
        labels = [f"{e.epc[-4:]} {e.quality.value}" for e in found]
        self._rec.log("world/tags", rr.Ellipsoids3D(centers=centers, half_sizes=half_sizes,
                                                    quaternions=rotations, labels=labels,
                                                    colors=(240, 180, 0)))

    def grasp(self, command: GraspCommand, feedback: GraspFeedback) -> None:
        """One more grasp: its point and closing axis."""
        self._grasps.append((np.asarray(command.position_m, float), feedback.holding))
        points = np.array([p for p, _ in self._grasps])
        colors = [(40, 200, 40) if held else (220, 40, 40) for _, held in self._grasps]
        self._rec.log("world/grasps", rr.Points3D(points, colors=colors, radii=0.008))
        axis = 0.5 * command.opening_m * np.array([np.cos(command.yaw_rad),
                                                   np.sin(command.yaw_rad), 0.0])
        self._rec.log("world/grasps/fingers", rr.Arrows3D(
            origins=[np.asarray(command.position_m) - axis], vectors=[2 * axis]))

    def close(self) -> None:
        """Flush everything to the file."""
        self._rec.flush()
        self._rec.disconnect()


class RecordingRobot(RobotWrapper):
    """``robot``, with every frame, RF read and grasp recorded by ``recorder`` at the
    robot's motion time."""

    def __init__(self, robot: Robot, recorder: RerunRecorder) -> None:
        super().__init__(robot)
        self.recorder = recorder

    def capture(self) -> RGBDFrame:
        frame = super().capture()
        self.recorder.at(self.motion_time_s)
        self.recorder.frame(frame)
        return frame

    def read_rfid(self) -> RFIDReads:
        reads = super().read_rfid()
        self.recorder.at(self.motion_time_s)
        self.recorder.reads(reads)
        return reads

    def grasp(self, command: GraspCommand) -> GraspFeedback:
        feedback = super().grasp(command)
        self.recorder.at(self.motion_time_s)
        self.recorder.grasp(command, feedback)
        return feedback
