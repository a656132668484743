"""RealSense capture without Drake: ``RealSenseStream`` opens a device by serial (or the only one),
or a recording, through one ``rs.pipeline`` code path; ``grab()`` returns a ``FrameResult`` with
RGB and depth in metres (depth scale from the device), optionally post-filtered and aligned to the
colour camera.

``pyrealsense2`` is imported when a stream is opened, not when this module is imported.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from station.hardware.realsense_config import (
    DeviceInfo,
    FrameResult,
    RealSenseConfig,
    RealSenseConfigError,
    RealSenseError,
    RealSenseTimeoutError,
    RealSenseUnavailableError,
    StreamIntrinsics,
    assess_depth,
    select_serial,
)

__all__ = ["RealSenseStream", "connected_serials", "import_pyrealsense2"]

_log = logging.getLogger("station.hardware.realsense")

_TIMEOUT_MESSAGE = "didn't arrive"
"""librealsense's text of a ``wait_for_frames`` timeout ("Frame didn't arrive within N")."""


def import_pyrealsense2():
    """The ``pyrealsense2`` module, or ``RealSenseUnavailableError`` saying how to install it."""
    try:
        import pyrealsense2 as rs
    except ImportError as error:  # the Debian package libusb-1.0-0 is also needed
        raise RealSenseUnavailableError(
            f"pyrealsense2 cannot be imported ({error}); install the PyPI package pyrealsense2 "
            "and the Debian package libusb-1.0-0") from error
    return rs


def connected_serials() -> list[str]:
    """Serial numbers of the RealSense devices connected now (``rs.context().query_devices()``)."""
    rs = import_pyrealsense2()
    serials = []
    for device in rs.context().query_devices():
        if device.supports(rs.camera_info.serial_number):
            serials.append(device.get_info(rs.camera_info.serial_number))
    return serials


def _info(rs, device, key, default: str = "") -> str:
    return device.get_info(key) if device.supports(key) else default


def _intrinsics(profile) -> StreamIntrinsics:
    i = profile.as_video_stream_profile().get_intrinsics()
    return StreamIntrinsics(int(i.width), int(i.height), float(i.fx), float(i.fy), float(i.ppx),
                            float(i.ppy), str(i.model).split(".")[-1],
                            tuple(float(c) for c in i.coeffs))


def _pose(extrinsics) -> np.ndarray:
    """4x4 transform from librealsense extrinsics (rotation stored column-major)."""
    X = np.eye(4)
    X[:3, :3] = np.asarray(extrinsics.rotation, dtype=float).reshape(3, 3).T
    X[:3, 3] = np.asarray(extrinsics.translation, dtype=float)
    return X


def _make_filters(rs, config: RealSenseConfig) -> list:
    f, filters = config.filters, []
    if f.spatial:
        spatial = rs.spatial_filter()
        spatial.set_option(rs.option.filter_magnitude, float(f.spatial_magnitude))
        spatial.set_option(rs.option.filter_smooth_alpha, float(f.spatial_alpha))
        spatial.set_option(rs.option.filter_smooth_delta, float(f.spatial_delta))
        filters.append(spatial)
    if f.temporal:
        temporal = rs.temporal_filter()
        temporal.set_option(rs.option.filter_smooth_alpha, float(f.temporal_alpha))
        temporal.set_option(rs.option.filter_smooth_delta, float(f.temporal_delta))
        filters.append(temporal)
    if f.hole_filling:
        filters.append(rs.hole_filling_filter(int(f.hole_filling_mode)))
    return filters


class RealSenseStream:
    """A started ``rs.pipeline`` for one ``RealSenseConfig``. Use as a context manager, or call
    ``open()`` / ``close()``. Not thread-safe."""

    def __init__(self, config: RealSenseConfig):
        config.validate()
        self.config = config
        self._rs = None
        self._pipeline = None
        self._filters: list = []
        self._align = None
        self._depth_scale = math.nan
        self.info: DeviceInfo | None = None

    def __enter__(self) -> RealSenseStream:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        return self._pipeline is not None

    def open(self) -> DeviceInfo:
        """Start streaming; returns (and keeps in ``info``) what the device reports. Raises
        ``RealSenseDeviceNotFoundError`` listing connected serials, or ``RealSenseConfigError``."""
        if self.is_open:
            return self.info
        rs = self._rs = import_pyrealsense2()
        c = self.config
        rs_config = rs.config()
        if c.recording is not None:
            rs_config.enable_device_from_file(str(c.recording), repeat_playback=c.loop_recording)
        else:
            rs_config.enable_device(select_serial(c.serial, connected_serials()))
        rs_config.enable_stream(rs.stream.depth, c.depth_width, c.depth_height, rs.format.z16,
                                c.fps)
        rs_config.enable_stream(rs.stream.color, c.width, c.height, rs.format.rgb8, c.fps)
        pipeline = rs.pipeline()
        try:
            if c.recording is not None:  # before start: a real-time player drops frames
                player = rs_config.resolve(rs.pipeline_wrapper(pipeline)).get_device()
                player.as_playback().set_real_time(c.real_time_playback)
            profile = pipeline.start(rs_config)
        except RuntimeError as error:
            source = f"recording {c.recording!r}" if c.recording else "device"
            raise RealSenseConfigError(
                f"{source} cannot stream depth z16 {c.depth_width}x{c.depth_height} and colour "
                f"rgb8 {c.width}x{c.height} at {c.fps} Hz: {error}") from error
        self._pipeline = pipeline
        try:
            self.info = self._read_info(profile)
        except Exception:
            self.close()
            raise
        self._filters = _make_filters(rs, c)
        self._align = rs.align(rs.stream.color) if c.align_to_color else None
        _log.info("RealSense %s (serial %s) streaming%s; depth scale %.6g m", self.info.name,
                  self.info.serial, " from " + str(c.recording) if c.recording else "",
                  self._depth_scale)
        return self.info

    def _read_info(self, profile) -> DeviceInfo:
        rs, c = self._rs, self.config
        device = profile.get_device()
        self._depth_scale = float(device.first_depth_sensor().get_depth_scale())
        if not self._depth_scale > 0:
            raise RealSenseConfigError(f"depth scale {self._depth_scale} [m] reported by the "
                                       "device: its depth-units option is unset")
        depth_profile = profile.get_stream(rs.stream.depth)
        color_profile = profile.get_stream(rs.stream.color)
        serial = _info(rs, device, rs.camera_info.serial_number)
        if c.serial and c.recording is not None and serial != c.serial:
            _log.warning("recording %s was made with serial %r, config asks for %r",
                         c.recording, serial, c.serial)
        return DeviceInfo(
            name=_info(rs, device, rs.camera_info.name), serial=serial,
            firmware=_info(rs, device, rs.camera_info.firmware_version),
            depth_scale_m=self._depth_scale, color=_intrinsics(color_profile),
            depth=_intrinsics(depth_profile),
            X_CD=_pose(depth_profile.get_extrinsics_to(color_profile)),
            from_recording=c.recording is not None)

    def close(self) -> None:
        """Stop streaming (idempotent)."""
        if self._pipeline is not None:
            try:
                self._pipeline.stop()
            except RuntimeError as error:  # already stopped by librealsense
                _log.debug("pipeline.stop(): %s", error)
        self._pipeline = None

    def _wait(self):
        try:
            return self._pipeline.wait_for_frames(self.config.timeout_ms)
        except RuntimeError as error:
            if _TIMEOUT_MESSAGE in str(error):
                end = " (end of the recording?)" if self.config.recording else ""
                raise RealSenseTimeoutError(f"no frameset from camera {self.config.name!r} "
                                            f"within {self.config.timeout_ms} ms{end}") from error
            raise RealSenseError(f"camera {self.config.name!r}: {error}") from error

    def grab(self) -> FrameResult:
        """Wait for the next frameset and convert it. Raises ``RealSenseTimeoutError``; an unusable
        depth image gives ``valid=False`` with the reason in ``status``."""
        if not self.is_open:
            raise RealSenseError(f"camera {self.config.name!r} is not open; call open() first")
        frames = self._wait()
        for block in self._filters:
            frames = block.process(frames).as_frameset()
        if self._align is not None:
            frames = self._align.process(frames)
        depth_frame, color_frame = frames.get_depth_frame(), frames.get_color_frame()
        if not depth_frame or not color_frame:
            raise RealSenseError(f"camera {self.config.name!r}: frameset lacks "
                                 f"{'depth' if not depth_frame else 'colour'}")
        counts = np.asarray(depth_frame.get_data(), dtype=np.uint16)
        depth_m = self._to_metres(counts)
        rgb = np.array(color_frame.get_data(), dtype=np.uint8, copy=True)
        valid, status, fraction = assess_depth(depth_m, self.config.min_valid_fraction)
        if not valid:
            _log.warning("camera %s frame %d invalid: %s", self.config.name,
                         depth_frame.get_frame_number(), status)
        return FrameResult(valid=valid, status=status, rgb=rgb, depth_m=depth_m,
                           timestamp_ms=float(frames.get_timestamp()),
                           frame_number=int(depth_frame.get_frame_number()),
                           valid_fraction=fraction)

    def _to_metres(self, counts: np.ndarray) -> np.ndarray:
        depth = counts.astype(np.float32) * np.float32(self._depth_scale)
        depth[depth > self.config.depth_max_m] = 0.0  # beyond range: no data
        return depth
