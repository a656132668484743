"""RealSense capture: configuration, results and errors.

Neither ``pyrealsense2`` nor ``pydrake`` is imported here, so these names can be exported from
``station`` without side effects. The capture itself is ``station.hardware.realsense_device`` (a
plain object around ``rs.pipeline``) and ``station.hardware.realsense`` (the Drake system).

Units: depth [m], image sizes [px], rates [Hz], timeouts [ms], focal lengths and principal points
[px]. Depth images follow the port contract's ``ImageDepth32F`` convention, as the simulated
camera does: ``0`` where there is no data: where the sensor has none (librealsense's 0 count)
and beyond ``depth_max_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from station.errors import CellFaultError, StationError

__all__ = [
    "RECORDING_SUFFIXES",
    "DeviceInfo",
    "FrameResult",
    "RealSenseConfig",
    "RealSenseConfigError",
    "RealSenseDeviceNotFoundError",
    "RealSenseError",
    "RealSenseFilters",
    "RealSenseTimeoutError",
    "RealSenseUnavailableError",
    "StreamIntrinsics",
    "assess_depth",
    "empty_frame",
    "select_serial",
]

RECORDING_SUFFIXES = (".db3", ".bag")
"""Recordings ``rs.pipeline`` plays: ROS 2 ``.db3`` (librealsense >= 2.56), ROS 1 ``.bag``."""


class RealSenseError(StationError):
    """Base of every RealSense capture error."""


class RealSenseUnavailableError(RealSenseError):
    """``pyrealsense2`` cannot be imported (install it, and the Debian package libusb-1.0-0)."""


class RealSenseConfigError(RealSenseError):
    """The configuration is invalid or the device/recording cannot provide the requested streams."""


class RealSenseDeviceNotFoundError(RealSenseError):
    """No device with the requested serial is connected (the message lists the connected ones)."""


class RealSenseTimeoutError(RealSenseError, CellFaultError):
    """No frameset arrived within ``RealSenseConfig.timeout_ms`` (or a recording has ended)."""


@dataclass
class RealSenseFilters:
    """librealsense post-processing filters, applied to depth before alignment (Intel's order:
    spatial, temporal, hole filling). Parameter ranges are librealsense's."""

    spatial: bool = False
    temporal: bool = False
    hole_filling: bool = False
    spatial_magnitude: int = 2
    """[iterations] 1..5."""
    spatial_alpha: float = 0.5
    """[-] smoothing weight 0.25..1."""
    spatial_delta: float = 20.0
    """[depth steps] edge-preserving threshold 1..50."""
    temporal_alpha: float = 0.4
    """[-] history weight 0..1."""
    temporal_delta: float = 20.0
    """[depth steps] 1..100."""
    hole_filling_mode: int = 1
    """0 fill from left, 1 farthest from around, 2 nearest from around."""


@dataclass
class RealSenseConfig:
    """One RealSense camera (a D435 by default): a live device, or a recording played through the
    same ``rs.pipeline`` code path."""

    name: str = "camera0"
    """Port prefix: ``<name>.rgb_image`` etc., as ``Scenario.cameras`` keys the simulated ones."""
    serial: str | None = None
    """Device serial number; ``None`` opens the only connected device."""
    recording: str | None = None
    """Path of a ``.db3`` or ``.bag`` recording to play instead of a device."""
    loop_recording: bool = False
    """Replay the recording from the start when it ends (else grabbing past the end times out)."""
    real_time_playback: bool = False
    """Play at the recorded rate (frames may be skipped); ``False``: every frame, in order."""
    width: int = 640
    """[px] colour stream (and aligned depth) width."""
    height: int = 480
    """[px] colour stream height."""
    depth_width: int = 640
    """[px] depth stream width."""
    depth_height: int = 480
    """[px] depth stream height."""
    fps: int = 30
    """[Hz] both streams; also the Drake system's update rate."""
    align_to_color: bool = True
    """Reproject depth into the colour camera (``rs.align``), as the port contract expects."""
    filters: RealSenseFilters = field(default_factory=RealSenseFilters)
    timeout_ms: int = 1000
    """[ms] longest wait for a frameset before ``RealSenseTimeoutError``."""
    depth_max_m: float = 3.0
    """[m] depths beyond this read 0, no data (the simulated D435's ``z_far``); ``inf`` keeps
    all."""
    min_valid_fraction: float = 0.01
    """[-] a frame whose fraction of pixels with a depth in (0, inf) is below this is invalid."""

    def validate(self) -> None:
        """Raise ``RealSenseConfigError`` naming the first bad field."""
        sizes = {"width": self.width, "height": self.height, "depth_width": self.depth_width,
                 "depth_height": self.depth_height, "fps": self.fps, "timeout_ms": self.timeout_ms}
        for key, value in sizes.items():
            if not isinstance(value, int) or value <= 0:
                raise RealSenseConfigError(f"RealSenseConfig.{key} must be a positive int, "
                                           f"got {value!r}")
        if not self.name:
            raise RealSenseConfigError("RealSenseConfig.name must be non-empty (e.g. 'camera0')")
        if not (self.depth_max_m > 0):
            raise RealSenseConfigError(f"depth_max_m must be > 0 [m], got {self.depth_max_m}")
        if not 0.0 <= self.min_valid_fraction <= 1.0:
            raise RealSenseConfigError("min_valid_fraction must be in [0, 1], got "
                                       f"{self.min_valid_fraction}")
        if self.filters.hole_filling_mode not in (0, 1, 2):
            raise RealSenseConfigError("filters.hole_filling_mode must be 0, 1 or 2, got "
                                       f"{self.filters.hole_filling_mode}")
        if self.recording is not None:
            path = Path(self.recording)
            if path.suffix.lower() not in RECORDING_SUFFIXES:
                raise RealSenseConfigError(f"recording {str(path)!r}: suffix must be one of "
                                           f"{RECORDING_SUFFIXES}")
            if not path.is_file():
                raise RealSenseConfigError(f"recording {str(path)!r} does not exist")


@dataclass(frozen=True)
class StreamIntrinsics:
    """Pinhole intrinsics of one stream [px]; ``model``/``coeffs`` are librealsense's distortion
    (the Drake ``CameraInfo`` outputs ignore distortion)."""

    width: int
    height: int
    fx: float
    fy: float
    ppx: float
    ppy: float
    model: str = "none"
    coeffs: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class DeviceInfo:
    """What the opened device (or recording) reports about itself."""

    name: str
    serial: str
    firmware: str
    depth_scale_m: float
    """[m per depth count] the depth sensor's depth-units option."""
    color: StreamIntrinsics
    depth: StreamIntrinsics
    """Intrinsics of the depth stream as captured (before alignment)."""
    X_CD: np.ndarray
    """4x4 pose of the depth camera D in the colour camera C (librealsense depth->colour
    extrinsics: ``p_C = R p_D + t``) [m]."""
    from_recording: bool


@dataclass
class FrameResult:
    """One grabbed frameset. ``valid`` is False (and ``status`` says why) when the depth cannot be
    used; the images are still filled so the failure can be inspected."""

    valid: bool
    status: str
    rgb: np.ndarray
    """(height, width, 3) uint8, RGB."""
    depth_m: np.ndarray
    """(h, w) float32 [m]; aligned to ``rgb`` when ``align_to_color``; 0 no data, inf too far."""
    timestamp_ms: float = 0.0
    """[ms] the frameset's device (or recorded) timestamp."""
    frame_number: int = -1
    valid_fraction: float = 0.0
    """[-] fraction of depth pixels in (0, inf)."""


def select_serial(requested: str | None, connected: list[str] | tuple[str, ...]) -> str:
    """The serial to open: ``requested`` if connected, else the only connected device."""
    listing = ", ".join(connected) if connected else "none"
    if requested:
        if requested in connected:
            return requested
        raise RealSenseDeviceNotFoundError(f"no RealSense device with serial {requested!r}; "
                                           f"connected serials: {listing}")
    if len(connected) == 1:
        return connected[0]
    if not connected:
        raise RealSenseDeviceNotFoundError("no RealSense device connected (connected serials: "
                                           "none); connect one or set RealSenseConfig.recording")
    raise RealSenseDeviceNotFoundError(f"{len(connected)} RealSense devices connected; set "
                                       f"RealSenseConfig.serial to one of: {listing}")


def assess_depth(depth_m: np.ndarray, min_valid_fraction: float) -> tuple[bool, str, float]:
    """``(valid, status, valid_fraction)`` of a depth image [m]: NaN anywhere, or fewer than
    ``min_valid_fraction`` of the pixels in (0, inf), make it invalid."""
    depth = np.asarray(depth_m)
    if depth.size == 0:
        return False, "depth image is empty", 0.0
    if np.isnan(depth).any():
        return False, f"depth contains {int(np.isnan(depth).sum())} NaN pixels", 0.0
    fraction = float(np.count_nonzero((depth > 0) & np.isfinite(depth)) / depth.size)
    if fraction == 0.0:
        return False, "depth is all zero or out of range (no valid pixel)", fraction
    if fraction < min_valid_fraction:
        return False, (f"only {fraction:.2%} of depth pixels valid (< min_valid_fraction "
                       f"{min_valid_fraction:.2%})"), fraction
    return True, "ok", fraction


def empty_frame(config: RealSenseConfig, status: str = "no frame grabbed yet") -> FrameResult:
    """An invalid placeholder of the configured output size."""
    h, w = (config.height, config.width) if config.align_to_color else (
        config.depth_height, config.depth_width)
    return FrameResult(valid=False, status=status,
                       rgb=np.zeros((config.height, config.width, 3), np.uint8),
                       depth_m=np.zeros((h, w), np.float32), timestamp_ms=math.nan)
