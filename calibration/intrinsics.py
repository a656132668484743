"""Pinhole intrinsics of the calibrated camera, taken from the camera itself (Drake's
``CameraInfo`` or the scenario's ``CameraConfig``; on hardware, the RealSense's reported
intrinsics), never hard-coded."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from calibration.errors import CameraIntrinsicsError

__all__ = ["CameraIntrinsics"]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole model in OpenCV's pixel convention (pixel centres at integer coordinates).

    width, height [px]; fx, fy focal lengths [px]; cx, cy principal point [px];
    distortion: OpenCV distortion coefficients (k1, k2, p1, p2, k3), zero for Drake renders.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = field(default=(0.0, 0.0, 0.0, 0.0, 0.0))

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0 or self.fx <= 0 or self.fy <= 0:
            raise CameraIntrinsicsError(
                f"intrinsics need positive size and focal lengths, got {self.width}x"
                f"{self.height} px, fx={self.fx}, fy={self.fy} px")

    @property
    def K(self) -> np.ndarray:  # noqa: N802 (standard name of the camera matrix)
        """3x3 camera matrix [px]."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist(self) -> np.ndarray:
        return np.asarray(self.distortion, dtype=float)

    @classmethod
    def from_camera_info(cls, info) -> CameraIntrinsics:
        """From ``pydrake.systems.sensors.CameraInfo`` (Drake uses OpenCV's convention)."""
        return cls(info.width(), info.height(), info.focal_x(), info.focal_y(),
                   info.center_x(), info.center_y())

    @classmethod
    def from_camera_config(cls, config) -> CameraIntrinsics:
        """From a ``pydrake.systems.sensors.CameraConfig`` (e.g. ``scenario.cameras[name]``)."""
        color, _ = config.MakeCameras()
        return cls.from_camera_info(color.core().intrinsics())

    def check_image(self, shape: tuple[int, ...]) -> None:
        """Raise :class:`CameraIntrinsicsError` if an image of ``shape`` is not this camera's."""
        if tuple(shape[:2]) != (self.height, self.width):
            raise CameraIntrinsicsError(
                f"image is {shape[1]}x{shape[0]} px but the intrinsics are for "
                f"{self.width}x{self.height} px")
