"""Write RealSense recordings from arrays, with no camera: a ``rs.software_device`` with a depth
("Stereo Module", z16) and a colour ("RGB Camera", rgb8) sensor, its depth-units option,
intrinsics and depth->colour extrinsics, recorded by ``rs.recorder`` to ``.db3`` (pyrealsense2 2.59
writes only ``.db3``; it still plays legacy ``.bag``). Playing the file through
``RealSenseStream`` exercises the live code path.

Useful for tests and for turning the twin's renders into "recorded" RealSense data. (A software
device cannot be added to an ``rs.context`` in pyrealsense2 2.59; recording and playing works.)
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from station.hardware.realsense_config import RealSenseConfigError, StreamIntrinsics
from station.hardware.realsense_device import import_pyrealsense2

__all__ = ["SyntheticStreams", "depth_to_counts", "write_recording"]

_log = logging.getLogger("station.hardware.realsense")


@dataclass
class SyntheticStreams:
    """The recorded device: stream intrinsics [px], extrinsics [m], depth units [m/count]."""

    color: StreamIntrinsics
    depth: StreamIntrinsics
    X_CD: np.ndarray = field(default_factory=lambda: np.eye(4))
    """4x4 pose of the depth camera in the colour camera (``p_C = R p_D + t``) [m]."""
    depth_units_m: float = 0.001
    """[m] per z16 count (a D435's default)."""
    fps: int = 30
    """[Hz] both streams."""
    serial: str = "000000000000"
    name: str = "Intel RealSense D435 (software)"


def depth_to_counts(depth_m: np.ndarray, depth_units_m: float) -> np.ndarray:
    """z16 counts of a depth image [m]; 0 (no data) where not finite, <= 0 or beyond 16 bit."""
    depth = np.asarray(depth_m, dtype=np.float64)
    counts = np.rint(np.where(np.isfinite(depth), depth, 0.0) / depth_units_m)
    counts[(counts <= 0) | (counts > np.iinfo(np.uint16).max)] = 0
    return counts.astype(np.uint16)


def _intrinsics(rs, s: StreamIntrinsics):
    i = rs.intrinsics()
    i.width, i.height, i.fx, i.fy, i.ppx, i.ppy = s.width, s.height, s.fx, s.fy, s.ppx, s.ppy
    i.model = getattr(rs.distortion, s.model)
    i.coeffs = list(s.coeffs)
    return i


def _video_stream(rs, kind, s: StreamIntrinsics, uid: int, fps: int, bpp: int, fmt):
    vs = rs.video_stream()
    vs.type, vs.index, vs.uid, vs.fps, vs.bpp, vs.fmt = kind, 0, uid, fps, bpp, fmt
    vs.width, vs.height, vs.intrinsics = s.width, s.height, _intrinsics(rs, s)
    return vs


def _extrinsics(rs, X_CD: np.ndarray):
    ex = rs.extrinsics()
    ex.rotation = [float(x) for x in np.asarray(X_CD)[:3, :3].T.ravel()]  # column-major
    ex.translation = [float(x) for x in np.asarray(X_CD)[:3, 3]]
    return ex


def _device(rs, streams: SyntheticStreams):
    device = rs.software_device()
    device.register_info(rs.camera_info.name, streams.name)
    device.register_info(rs.camera_info.serial_number, streams.serial)
    depth_sensor = device.add_sensor("Stereo Module")
    color_sensor = device.add_sensor("RGB Camera")
    depth_sensor.add_read_only_option(rs.option.depth_units, float(streams.depth_units_m))
    depth_profile = depth_sensor.add_video_stream(_video_stream(
        rs, rs.stream.depth, streams.depth, 0, streams.fps, 2, rs.format.z16))
    color_profile = color_sensor.add_video_stream(_video_stream(
        rs, rs.stream.color, streams.color, 1, streams.fps, 3, rs.format.rgb8))
    depth_profile = depth_profile.as_video_stream_profile()
    color_profile = color_profile.as_video_stream_profile()
    depth_profile.register_extrinsics_to(color_profile, _extrinsics(rs, streams.X_CD))
    return device, ((depth_sensor, depth_profile, 2), (color_sensor, color_profile, 3))


def _check_frame(rgb, depth_m, streams: SyntheticStreams, index: int) -> None:
    c, d = streams.color, streams.depth
    if rgb.shape != (c.height, c.width, 3) or rgb.dtype != np.uint8:
        raise RealSenseConfigError(f"frame {index}: rgb must be uint8 ({c.height}, {c.width}, 3), "
                                   f"got {rgb.dtype} {rgb.shape}")
    if depth_m.shape != (d.height, d.width):
        raise RealSenseConfigError(f"frame {index}: depth must be ({d.height}, {d.width}) [m], "
                                   f"got {depth_m.shape}")


def _await_delivery(queue, index: int, timeout_ms: int = 2000) -> None:
    """Wait until the injected frame has passed the recorder (which drops frames if flooded)."""
    delivered, _ = queue.try_wait_for_frame(timeout_ms)
    if not delivered:
        raise RealSenseConfigError(f"frame {index} was not delivered by the software device "
                                   f"within {timeout_ms} ms")


def write_recording(path: str | Path, frames: Iterable[tuple[np.ndarray, np.ndarray]],
                    streams: SyntheticStreams) -> int:
    """Record ``frames`` = ``(rgb uint8 (h, w, 3), depth [m] (h, w))`` pairs to ``path``
    (``.db3``) at ``streams.fps``; returns the number of framesets written."""
    path = Path(path)
    if path.suffix.lower() != ".db3":
        raise RealSenseConfigError(f"recording {str(path)!r}: librealsense 2.59 records only "
                                   "'.db3' (legacy '.bag' can be played, not written)")
    rs = import_pyrealsense2()
    device, sensors = _device(rs, streams)
    recorder = rs.recorder(str(path), device)
    queue = rs.frame_queue(64)
    for sensor, profile, _ in sensors:
        sensor.open(profile)
        sensor.start(queue)
    keep_alive, period_ms, count = [], 1000.0 / streams.fps, 0
    for count, (rgb, depth_m) in enumerate(frames, start=1):
        rgb, depth_m = np.ascontiguousarray(rgb), np.asarray(depth_m)
        _check_frame(rgb, depth_m, streams, count - 1)
        arrays = (depth_to_counts(depth_m, streams.depth_units_m), rgb)
        keep_alive.extend(arrays)  # librealsense reads the buffers after on_video_frame returns
        for (sensor, profile, bpp), pixels in zip(sensors, arrays, strict=True):
            frame = rs.software_video_frame()
            frame.pixels, frame.bpp, frame.stride = pixels, bpp, pixels.shape[1] * bpp
            frame.timestamp, frame.frame_number = (count - 1) * period_ms, count - 1
            frame.domain, frame.profile = rs.timestamp_domain.hardware_clock, profile
            sensor.on_video_frame(frame)
            _await_delivery(queue, count - 1)
    for sensor, _, _ in sensors:
        sensor.stop()
        sensor.close()
    recorder.pause()
    del recorder  # the file is finalised when the recorder is destroyed
    _log.info("wrote %d framesets to %s", count, path)
    return count
