"""The RealSense on the hardware station: ``<camera>.*`` ports read from a live D435 (selected
by serial) or a ``.db3`` recording (dry runs), through ``station.hardware.realsense_device``, with
the same images, intrinsics and no-data convention as the twin (0: no data).

The pose ``<camera>.X_WC`` is the scenario's (the calibration's fragment sets it:
``apps/calibrate_camera.py``), computed as the twin places the camera: its ``X_PB`` on its base
frame in the plant of the scenario's directives, then ``X_BC``. A frame is grabbed when the
depth is read (the perception stage reads depth first); the colour and validity read after it
are of the same frameset.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.sensors import ImageDepth32F, ImageRgba8U

from station.errors import StationError
from station.hardware.realsense import camera_info
from station.hardware.realsense_config import RealSenseConfig
from station.hardware.realsense_device import RealSenseStream

__all__ = ["HardwareCamera"]


class HardwareCamera:
    def __init__(self, config: RealSenseConfig, X_WC: RigidTransform) -> None:
        self.name, self.X_WC = config.name, RigidTransform(X_WC)
        self.stream = RealSenseStream(config)
        self.info = self.stream.open()
        self._color_info = camera_info(self.info.color)
        self._depth_info = (self._color_info if config.align_to_color
                            else camera_info(self.info.depth))
        self._frame = None

    def close(self) -> None:
        self.stream.close()

    def read(self, port: str):
        key = port.removeprefix(f"{self.name}.")
        if key == "depth_image_32f" or self._frame is None:
            self._frame = self.stream.grab()
        frame = self._frame
        if key == "depth_image_32f":
            depth = np.asarray(frame.depth_m, dtype=np.float32)
            image = ImageDepth32F(depth.shape[1], depth.shape[0])
            image.mutable_data[:, :, 0] = np.where(np.isfinite(depth), depth, 0.0)
            return image
        if key == "rgb_image":
            rgb = np.asarray(frame.rgb, dtype=np.uint8)
            image = ImageRgba8U(rgb.shape[1], rgb.shape[0])
            image.mutable_data[:, :, :3] = rgb[..., :3]
            image.mutable_data[:, :, 3] = 255
            return image
        if key == "X_WC":
            return RigidTransform(self.X_WC)
        if key == "camera_info":
            return self._color_info
        if key == "depth_camera_info":
            return self._depth_info
        if key == "frame_valid":
            return np.array([1.0 if frame.valid else 0.0])
        raise StationError(f"{port}: not a camera port")
