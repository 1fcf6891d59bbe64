"""A RealSense camera (D415, D435 and kin) through pyrealsense2.

Colour (rgb8) and depth (z16) streams; depth aligned to colour (``rs.align``) unless the
two streams already share their intrinsics and frame, the colour stream's factory
intrinsics as :class:`~fusebot.geometry.CameraIntrinsics` (librealsense's
``rs2_intrinsics`` is OpenCV's convention, as ours), depth in meters from the sensor's
depth scale, each frame's timestamp. The camera may be a device on USB (by serial
number), a recording played back (``playback``), or the SDK's software device fed with
images (:class:`SoftwareRealSense`); a session can be recorded (``record_to``).
librealsense 2.59 records ROS 2 bags (``.db3``), not ROS 1 ``.bag`` files.
"""

from __future__ import annotations

import ctypes
import logging
from pathlib import Path

import numpy as np

from fusebot.drivers.parts import CameraFrame
from fusebot.geometry import CameraIntrinsics
from fusebot.robot import RobotError
from fusebot.validation import InputError

log = logging.getLogger(__name__)


def sdk():
    """The ``pyrealsense2`` module. The SDK links libusb-1.0; where the system has none,
    the copy of the ``libusb-package`` wheel is loaded first (its extra installs it)."""
    try:
        import pyrealsense2
    except ImportError as err:
        if "libusb" not in str(err):
            raise
        import libusb_package

        ctypes.CDLL(str(libusb_package.get_library_path()), mode=ctypes.RTLD_GLOBAL)
        import pyrealsense2
    return pyrealsense2


class RealSenseCamera:
    """A RealSense camera streaming colour and depth; use as a context manager, or
    :meth:`start` and :meth:`stop`.

    Args:
        serial: the device's serial number (None: the first one found).
        width, height, fps: the streams' mode (both streams alike).
        playback: a recording to play back instead of a device (frame by frame, not in
            real time).
        record_to: a ``.db3`` file to record the session to.
        software: a :class:`SoftwareRealSense` to stream from instead of a device (its
            sensors are opened here, their frames matched by the SDK's syncer).
        timeout_s: how long to wait for a frame, seconds.
    """

    def __init__(self, serial: str | None = None, width: int = 640, height: int = 480,
                 fps: int = 30, playback: Path | None = None, record_to: Path | None = None,
                 software: SoftwareRealSense | None = None,
                 timeout_s: float = 5.0) -> None:
        if playback is not None and (record_to is not None or software is not None):
            raise InputError("playback: a recording plays back alone (no record_to, software)")
        if record_to is not None and Path(record_to).suffix != ".db3":
            raise InputError(f"record_to: librealsense records .db3 files, got {record_to}")
        self.serial, self.width, self.height, self.fps = serial, width, height, fps
        self.playback, self.record_to = playback, record_to
        self.timeout_s = timeout_s
        self._software = software
        self._source = None  # where frames come from: an rs.pipeline or an rs.syncer
        self._stop = None
        self._align = None
        self.depth_scale_m = float("nan")
        self._intrinsics: CameraIntrinsics | None = None

    def start(self) -> RealSenseCamera:
        """Start streaming.

        Raises:
            RobotError: no such device or recording, or the device refused the mode.
        """
        rs = sdk()
        if self._software is not None:
            self._source, self._stop = self._software.open(self.record_to)
            depth, color = self._software.profiles
            self.depth_scale_m = self._software.depth_scale_m
        else:
            self._start_pipeline(rs)
            profile = self._source.get_active_profile()
            self.depth_scale_m = float(profile.get_device().first_depth_sensor().get_depth_scale())
            color = profile.get_stream(rs.stream.color).as_video_stream_profile()
            depth = profile.get_stream(rs.stream.depth).as_video_stream_profile()
        self._intrinsics = _intrinsics(color.get_intrinsics())
        if any(abs(c) > 1e-6 for c in color.get_intrinsics().coeffs):
            log.warning("realsense: the colour stream's distortion is not modelled (pinhole "
                        "intrinsics only): %s", color.get_intrinsics().coeffs)
        same_frame = (_intrinsics(depth.get_intrinsics()) == self._intrinsics
                      and _is_identity(depth.get_extrinsics_to(color)))
        self._align = None if same_frame else rs.align(rs.stream.color)
        return self

    def _start_pipeline(self, rs) -> None:
        """Stream from a device or a recording through an ``rs.pipeline``."""
        config = rs.config()
        if self.playback is not None:
            config.enable_device_from_file(str(self.playback), repeat_playback=False)
        else:
            if self.serial is not None:
                config.enable_device(self.serial)
            config.enable_stream(rs.stream.depth, self.width, self.height, rs.format.z16, self.fps)
            config.enable_stream(rs.stream.color, self.width, self.height, rs.format.rgb8, self.fps)
            if self.record_to is not None:
                config.enable_record_to_file(str(self.record_to))
        pipeline = rs.pipeline()
        try:
            profile = pipeline.start(config)
        except RuntimeError as err:
            raise RobotError(f"realsense: cannot start ({err})") from err
        if profile.get_device().is_playback():
            profile.get_device().as_playback().set_real_time(False)
        self._source, self._stop = pipeline, pipeline.stop

    def stop(self) -> None:
        if self._stop is not None:
            self._stop()
        self._source = self._stop = None

    def __enter__(self) -> RealSenseCamera:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def intrinsics(self) -> CameraIntrinsics:
        if self._intrinsics is None:
            raise RobotError("realsense: not started")
        return self._intrinsics

    def capture(self) -> CameraFrame:
        """The next frame with both colour and depth (from a live device, frames queued
        before the call are dropped: the camera's view now, not a moment ago; a recording
        or a software device gives its frames in order).

        Raises:
            RobotError: no frame within ``timeout_s``.
        """
        frames = self.frames(self.timeout_s)
        if frames is None:
            raise RobotError(f"realsense: no frame within {self.timeout_s:g} s")
        return frames

    def frames(self, timeout_s: float) -> CameraFrame | None:
        """The next frame with both colour and depth, or None after ``timeout_s``."""
        if self._source is None:
            raise RobotError("realsense: not started")
        live = self._software is None and self.playback is None
        while live and self._source.poll_for_frames():  # drop what was queued before
            pass
        ok, frames = self._source.try_wait_for_frames(int(timeout_s * 1000))
        while ok and not (frames.get_depth_frame() and frames.get_color_frame()):
            ok, frames = self._source.try_wait_for_frames(int(timeout_s * 1000))
        if not ok:
            return None
        if self._align is not None:
            frames = self._align.process(frames)
        color, depth = frames.get_color_frame(), frames.get_depth_frame()
        rgb = np.asanyarray(color.get_data()).copy()
        z = np.asanyarray(depth.get_data()).astype(np.float32) * np.float32(self.depth_scale_m)
        z[z == 0] = np.nan
        return CameraFrame(rgb, z, color.get_timestamp() / 1e3)


def _intrinsics(i) -> CameraIntrinsics:
    """librealsense's ``rs2_intrinsics`` as ours (the same OpenCV convention)."""
    return CameraIntrinsics(int(i.width), int(i.height), float(i.fx), float(i.fy),
                            float(i.ppx), float(i.ppy))


def _is_identity(extrinsics) -> bool:
    return (np.allclose(np.reshape(extrinsics.rotation, (3, 3)), np.eye(3), atol=1e-9)
            and np.allclose(extrinsics.translation, 0.0, atol=1e-9))


class SoftwareRealSense:
    """A camera made of the SDK's software device: the colour and depth images given to
    :meth:`push` stream through librealsense as a device's would, to a
    :class:`RealSenseCamera` made with ``software=`` (which can record them). For testing
    the camera path without hardware, or replaying images from elsewhere through the SDK.

    Args:
        intrinsics: the images' pinhole intrinsics (both streams alike, one frame).
        fps: the streams' nominal rate; frame ``k`` is stamped ``k / fps`` seconds.
        depth_scale_m: meters per depth unit (the D400's 1 mm).
    """

    def __init__(self, intrinsics: CameraIntrinsics, fps: int = 30,
                 depth_scale_m: float = 0.001) -> None:
        rs = sdk()
        self._rs, self.fps, self.depth_scale_m = rs, fps, depth_scale_m
        self.intrinsics = intrinsics
        self._device = rs.software_device()
        self._device.register_info(rs.camera_info.name, "FuseBot software camera")
        self._depth = self._device.add_sensor("Stereo Module")
        self._color = self._device.add_sensor("RGB Camera")
        self._depth.add_read_only_option(rs.option.depth_units, depth_scale_m)
        self._depth_profile = self._depth.add_video_stream(
            self._stream(rs.stream.depth, rs.format.z16, 2, 0)).as_video_stream_profile()
        self._color_profile = self._color.add_video_stream(
            self._stream(rs.stream.color, rs.format.rgb8, 3, 1)).as_video_stream_profile()
        same = rs.extrinsics()
        same.rotation, same.translation = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], [0.0, 0.0, 0.0]
        self._depth_profile.register_extrinsics_to(self._color_profile, same)
        self._device.create_matcher(rs.matchers.default)
        self._frame = 0

    @property
    def profiles(self) -> tuple:
        """(depth, colour) stream profiles."""
        return self._depth_profile, self._color_profile

    def open(self, record_to: Path | None = None) -> tuple:
        """Open and start both sensors into an ``rs.syncer`` (recording to ``record_to``
        when given); returns (the syncer, a function that stops them)."""
        rs = self._rs
        recorder = None if record_to is None else rs.recorder(str(record_to), self._device)
        syncer = rs.syncer(4)
        for sensor, profile in ((self._depth, self._depth_profile),
                                (self._color, self._color_profile)):
            sensor.open(profile)
            sensor.start(syncer)

        def stop() -> None:
            nonlocal recorder
            for sensor in (self._depth, self._color):
                sensor.stop()
                sensor.close()
            recorder = None  # the recording is written out when its recorder goes

        return syncer, stop

    def _stream(self, kind, fmt, bytes_per_pixel: int, uid: int):
        rs, k = self._rs, self.intrinsics
        i = rs.intrinsics()
        i.width, i.height, i.fx, i.fy, i.ppx, i.ppy = k.width, k.height, k.fx, k.fy, k.cx, k.cy
        i.model, i.coeffs = rs.distortion.none, [0.0] * 5
        s = rs.video_stream()
        s.type, s.index, s.uid, s.width, s.height = kind, 0, uid, k.width, k.height
        s.fps, s.bpp, s.fmt, s.intrinsics = self.fps, bytes_per_pixel, fmt, i
        return s

    def push(self, rgb: np.ndarray, depth_m: np.ndarray) -> None:
        """Stream one frame: (H, W, 3) uint8 colour and (H, W) depth in meters (NaN, or
        beyond the z16 range, is no return)."""
        rs = self._rs
        units = np.round(np.nan_to_num(depth_m, nan=0.0) / self.depth_scale_m)
        z16 = np.where((units > 0) & (units < 65536), units, 0).astype(np.uint16)
        stamp_ms = 1e3 * self._frame / self.fps
        for sensor, profile, pixels in ((self._depth, self._depth_profile, z16),
                                        (self._color, self._color_profile,
                                         np.ascontiguousarray(rgb, dtype=np.uint8))):
            frame = rs.software_video_frame()
            frame.pixels, frame.bpp = pixels, pixels.itemsize * (3 if pixels.ndim == 3 else 1)
            frame.stride = frame.bpp * pixels.shape[1]
            frame.timestamp, frame.domain = stamp_ms, rs.timestamp_domain.hardware_clock
            frame.frame_number, frame.profile = self._frame, profile
            if sensor is self._depth:
                frame.depth_units = self.depth_scale_m
            sensor.on_video_frame(frame)
        self._frame += 1
