"""An episode's sensor streams as a ROS 2 bag (rosbag2, MCAP storage), without ROS, through
``rosbags`` (extra ``[ros]``); and a :class:`~fusebot.robot.Robot` that replays one.

Topics (stamps: the robot's motion clock, seconds from the episode's start):

- ``/camera/color/image_raw``: ``sensor_msgs/msg/Image``, rgb8;
- ``/camera/aligned_depth_to_color/image_raw``: ``sensor_msgs/msg/Image``, 16UC1, depth
  along the optical axis in millimeters, 0 for no return (REP 118; the D415's own format);
- ``/camera/color/camera_info``: ``sensor_msgs/msg/CameraInfo`` (plumb_bob, no distortion;
  K in OpenCV's convention, as :class:`~fusebot.geometry.CameraIntrinsics`);
- ``/tf``: ``tf2_msgs/msg/TFMessage``, ``world`` -> ``camera_color_optical_frame`` (the
  camera's pose at each frame; OpenCV axes: x right, y down, z forward);
- ``/rfid/reads``: ``fusebot_msgs/msg/RfidReads`` (:data:`RFID_READS_MSG`), every read since
  the previous message, antenna positions in ``world``;
- ``/fusebot/episode``: ``std_msgs/msg/String``, once, JSON: the workspace box (m), the
  target's description and the tag database (what the searcher is told).

A real robot's bag with these topics replays through the searcher as the simulated one
does: ``fusebot map --bag FILE``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from scipy.spatial.transform import Rotation

from fusebot.geometry import CameraIntrinsics, Workspace
from fusebot.robot import (
    GraspCommand,
    GraspFeedback,
    RFIDReads,
    RGBDFrame,
    Robot,
    RobotWrapper,
)
from fusebot.task import TagDatabase, TaggedItem, TargetDescription
from fusebot.validation import InputError

#: The RF reads' message: one entry per read, the arrays of equal length.
RFID_READS_MSG = """\
# Every read a reader reported since the previous message; one entry per read.
std_msgs/Header header                   # stamp: when the batch was taken; frame: antennas'
string[] epc                             # the tag that answered
uint16[] antenna_port                    # the reader's port (offsets are per port, channel)
float64[] timestamp_s                    # reader clock of each read (NaN: not reported)
float64[] frequency_hz                   # carrier frequency
float64[] phase_rad                      # [0, 2 pi), grows with distance
float64[] rssi_dbm                       # received signal strength
geometry_msgs/Point[] antenna_position   # m, in header.frame_id
"""
RFID_READS_TYPE = "fusebot_msgs/msg/RfidReads"
TOPICS = {
    "rgb": ("/camera/color/image_raw", "sensor_msgs/msg/Image"),
    "depth": ("/camera/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image"),
    "info": ("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo"),
    "tf": ("/tf", "tf2_msgs/msg/TFMessage"),
    "reads": ("/rfid/reads", RFID_READS_TYPE),
    "episode": ("/fusebot/episode", "std_msgs/msg/String"),
}
WORLD_FRAME, CAMERA_FRAME = "world", "camera_color_optical_frame"
DEPTH_UNIT_M = 0.001


def typestore():
    """ROS 2 Jazzy's message types plus :data:`RFID_READS_TYPE`."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(RFID_READS_MSG, RFID_READS_TYPE))
    return store


class BagWriter:
    """Writes the topics of the module doc to a new bag directory ``path`` (MCAP); use it as
    a context manager, or :meth:`close` it."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"bag: {self.path} exists; rosbag2 writes a new directory")
        self._types = typestore()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections = {key: self._writer.add_connection(topic, msgtype,
                                                              typestore=self._types)
                             for key, (topic, msgtype) in TOPICS.items()}

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._writer.close()

    def _write(self, key: str, message, time_s: float) -> None:
        msgtype = TOPICS[key][1]
        data = self._types.serialize_cdr(message, msgtype)
        self._writer.write(self._connections[key], int(round(time_s * 1e9)), data)

    def _header(self, time_s: float, frame_id: str):
        t = self._types.types
        ns = int(round(time_s * 1e9))
        stamp = t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def episode(self, workspace: Workspace, target: TargetDescription,
                database: TagDatabase) -> None:
        """What the searcher is told, once, at time 0."""
        text = json.dumps({
            "workspace_m": [workspace.x_min_m, workspace.x_max_m, workspace.y_min_m,
                            workspace.y_max_m, workspace.height_m],
            "target": {"dims_m": list(target.dims_m), "epc": target.epc, "color": target.color},
            "tags": [{"epc": i.epc, "name": i.name, "dims_m": list(i.dims_m)} for i in database],
        })
        self._write("episode", self._types.types["std_msgs/msg/String"](data=text), 0.0)

    def frame(self, frame: RGBDFrame, time_s: float) -> None:
        """One RGB-D frame: color, depth (mm), camera info and the camera's pose."""
        t = self._types.types
        K = frame.intrinsics
        header = self._header(time_s, CAMERA_FRAME)
        rgb = np.ascontiguousarray(frame.rgb, dtype=np.uint8)
        self._write("rgb", t["sensor_msgs/msg/Image"](
            header=header, height=K.height, width=K.width, encoding="rgb8", is_bigendian=0,
            step=3 * K.width, data=rgb.reshape(-1)), time_s)
        depth = np.asarray(frame.depth_m, dtype=np.float64)
        mm = np.where(np.isfinite(depth), np.round(depth / DEPTH_UNIT_M), 0.0)
        mm = np.clip(mm, 0, np.iinfo(np.uint16).max).astype("<u2")
        self._write("depth", t["sensor_msgs/msg/Image"](
            header=header, height=K.height, width=K.width, encoding="16UC1", is_bigendian=0,
            step=2 * K.width, data=mm.view(np.uint8).reshape(-1)), time_s)
        P = np.hstack([K.matrix(), np.zeros((3, 1))])
        roi = t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0,
                                                    width=0, do_rectify=False)
        self._write("info", t["sensor_msgs/msg/CameraInfo"](
            header=header, height=K.height, width=K.width, distortion_model="plumb_bob",
            d=np.zeros(5), k=K.matrix().reshape(-1), r=np.eye(3).reshape(-1),
            p=P.reshape(-1), binning_x=0, binning_y=0, roi=roi), time_s)
        T = np.asarray(frame.T_world_cam, dtype=float)
        x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
        transform = t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](x=T[0, 3], y=T[1, 3], z=T[2, 3]),
            rotation=t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w))
        stamped = t["geometry_msgs/msg/TransformStamped"](
            header=self._header(time_s, WORLD_FRAME), child_frame_id=CAMERA_FRAME,
            transform=transform)
        self._write("tf", t["tf2_msgs/msg/TFMessage"](transforms=[stamped]), time_s)

    def reads(self, reads: RFIDReads, time_s: float) -> None:
        """One batch of RF reads."""
        t = self._types.types
        points = [t["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]) for p in reads.antenna_m]
        self._write("reads", t[RFID_READS_TYPE](
            header=self._header(time_s, WORLD_FRAME), epc=[str(e) for e in reads.epc],
            antenna_port=np.asarray(reads.antenna_port, dtype=np.uint16),
            timestamp_s=np.asarray(reads.timestamp_s, float),
            frequency_hz=np.asarray(reads.frequency_hz, float),
            phase_rad=np.asarray(reads.phase_rad, float),
            rssi_dbm=np.asarray(reads.rssi_dbm, float), antenna_position=points), time_s)


class BagRecordingRobot(RobotWrapper):
    """``robot``, with every frame and batch of RF reads written by ``writer`` at the
    robot's motion time (the episode's description first)."""

    def __init__(self, robot: Robot, writer: BagWriter, target: TargetDescription,
                 database: TagDatabase) -> None:
        super().__init__(robot)
        self.writer = writer
        writer.episode(robot.workspace, target, database)

    def capture(self) -> RGBDFrame:
        frame = super().capture()
        self.writer.frame(frame, self.motion_time_s)
        return frame

    def read_rfid(self) -> RFIDReads:
        reads = super().read_rfid()
        self.writer.reads(reads, self.motion_time_s)
        return reads


class BagRobot:
    """A :class:`~fusebot.robot.Robot` that replays a bag: each :meth:`capture` returns the
    bag's next frame and each :meth:`read_rfid` its next batch of reads, in the order they
    were recorded, whatever the moves asked (a searcher that asks for the same calls as the
    one recorded sees the same data). It cannot grasp.

    Attributes:
        target: the target's description from the bag.
        database: the tag database from the bag.

    Raises:
        InputError: ``path`` is not a bag with these topics, naming what is missing.
    """

    def __init__(self, path: str | Path) -> None:
        types = typestore()
        messages: dict[str, list] = {key: [] for key in TOPICS}
        by_topic = {topic: key for key, (topic, _) in TOPICS.items()}
        if not Path(path).is_dir():
            raise InputError(f"bag: no rosbag2 directory {str(path)!r}")
        if not (Path(path) / "metadata.yaml").is_file():
            raise InputError(f"bag: {path} holds no metadata.yaml: not a rosbag2 folder "
                             "(`fusebot record --out` writes one)")
        try:
            with Reader(path) as reader:
                for connection, stamp_ns, raw in reader.messages():
                    key = by_topic.get(connection.topic)
                    if key is not None:
                        msg = types.deserialize_cdr(raw, connection.msgtype)
                        messages[key].append((stamp_ns * 1e-9, msg))
        except (ReaderError, SerdeError, OSError) as err:  # cut short, or not rosbag2's
            raise InputError(f"bag: {path} cannot be read: {_first_line(err)}") from None
        missing = [TOPICS[k][0] for k in ("rgb", "depth", "info", "tf", "episode")
                   if not messages[k]]
        if missing:
            raise InputError(f"bag: {path} has no messages on {', '.join(missing)}")
        try:
            self._take(messages)
        except (ValueError, KeyError, IndexError, TypeError) as err:  # not what record wrote
            raise InputError(f"bag: {path}: its messages are not a FuseBot recording "
                             f"({type(err).__name__}: {_first_line(err)})") from None
        self._time_s = 0.0

    def _take(self, messages: dict[str, list]) -> None:
        """Keep the recording's description, frames and reads from its ``messages``
        ({key of TOPICS: [(stamp s, message)]})."""
        episode = json.loads(messages["episode"][0][1].data)
        x0, x1, y0, y1, height = episode["workspace_m"]
        self._workspace = Workspace(x0, x1, y0, y1, height)
        target = episode["target"]
        self.target = TargetDescription(tuple(target["dims_m"]), target["epc"], target["color"])
        self.database = TagDatabase(TaggedItem(t["epc"], t["name"], tuple(t["dims_m"]))
                                    for t in episode["tags"])
        info = messages["info"][0][1]
        k = np.asarray(info.k).reshape(3, 3)
        self._intrinsics = CameraIntrinsics(int(info.width), int(info.height), float(k[0, 0]),
                                            float(k[1, 1]), float(k[0, 2]),
                                            float(k[1, 2]))
        streams = zip(messages["rgb"], messages["depth"], messages["tf"], strict=True)
        self._frames = [(s, self._frame(rgb, depth, tf))
                        for (s, rgb), (_, depth), (_, tf) in streams]
        self._reads = [(s, _reads(msg)) for s, msg in messages["reads"]]

    def _frame(self, rgb, depth, tf) -> RGBDFrame:
        K = self._intrinsics
        color = np.asarray(rgb.data, dtype=np.uint8).reshape(K.height, K.width, 3)
        mm = np.asarray(depth.data, dtype=np.uint8).view("<u2").reshape(K.height, K.width)
        depth_m = np.where(mm > 0, mm * DEPTH_UNIT_M, np.nan).astype(np.float32)
        pose = tf.transforms[0].transform
        T = np.eye(4)
        q = pose.rotation
        T[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
        T[:3, 3] = [pose.translation.x, pose.translation.y, pose.translation.z]
        return RGBDFrame(color, depth_m, T, K)

    @property
    def workspace(self) -> Workspace:
        return self._workspace

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    @property
    def motion_time_s(self) -> float:
        return self._time_s

    def move_camera(self, T_world_cam: np.ndarray) -> None:
        """The bag's frames were taken where the recorded robot went: nothing to do."""

    def capture(self) -> RGBDFrame:
        if not self._frames:
            raise RuntimeError("bag: no frame left to replay")
        self._time_s, frame = self._frames.pop(0)
        return frame

    def read_rfid(self) -> RFIDReads:
        if not self._reads:
            return RFIDReads.empty()
        self._time_s, reads = self._reads.pop(0)
        return reads

    def grasp(self, command: GraspCommand) -> GraspFeedback:
        raise RuntimeError("bag: a recording cannot grasp")


def _reads(msg) -> RFIDReads:
    """An ``RfidReads`` message as :class:`~fusebot.robot.RFIDReads`."""
    antenna = np.array([[p.x, p.y, p.z] for p in msg.antenna_position], dtype=float)
    return RFIDReads(np.array(msg.epc, dtype=str), antenna.reshape(-1, 3),
                     np.asarray(msg.frequency_hz, float), np.asarray(msg.phase_rad, float),
                     np.asarray(msg.rssi_dbm, float), np.asarray(msg.timestamp_s, float),
                     np.asarray(msg.antenna_port, dtype=int))


def _first_line(err: Exception) -> str:
    """An exception's message, its first line only."""
    return (str(err).splitlines() or [type(err).__name__])[0]
