"""``RealSenseCamera``: a Drake ``LeafSystem`` around ``pyrealsense2`` that exports the simulated
camera's ports (see ``station.ports.CAMERA_PORTS``), so the rest of the stack cannot tell a real
D435 (or a recording of one) from the twin's ``RgbdSensorDiscrete``:

- ``<name>.rgb_image`` (``ImageRgba8U``, alpha 255), ``<name>.depth_image_32f`` (``ImageDepth32F``
  [m], aligned to colour; 0 no data, beyond ``depth_max_m`` included), ``<name>.X_WC``
  (``RigidTransform``: the configured pose, e.g. from calibration, which the device cannot know);
- ``<name>.camera_info`` (``CameraInfo`` of the colour image
  and so of the aligned depth), ``<name>.depth_camera_info`` (``CameraInfo`` of the depth image
  output), ``<name>.frame_valid`` (vector of 1: 1.0 when the latest depth is usable, else 0.0).

A periodic unrestricted update at ``fps`` pulls the next frameset into the system's state (so a
frame timeout raises ``RealSenseTimeoutError`` out of the simulator). ``grab()`` works without a
simulator. Importing this module imports pydrake but not pyrealsense2 (that happens on open).
"""

from __future__ import annotations

import logging

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.sensors import CameraInfo, ImageDepth32F, ImageRgba8U

from station.hardware.realsense_config import (
    DeviceInfo,
    FrameResult,
    RealSenseConfig,
    RealSenseConfigError,
    RealSenseDeviceNotFoundError,
    RealSenseError,
    RealSenseFilters,
    RealSenseTimeoutError,
    RealSenseUnavailableError,
    StreamIntrinsics,
    assess_depth,
    empty_frame,
    select_serial,
)
from station.hardware.realsense_device import RealSenseStream, connected_serials

__all__ = [
    "DeviceInfo",
    "FrameResult",
    "RealSenseCamera",
    "RealSenseConfig",
    "RealSenseConfigError",
    "RealSenseDeviceNotFoundError",
    "RealSenseError",
    "RealSenseFilters",
    "RealSenseStream",
    "RealSenseTimeoutError",
    "RealSenseUnavailableError",
    "StreamIntrinsics",
    "assess_depth",
    "camera_info",
    "connected_serials",
    "select_serial",
]

_log = logging.getLogger("station.hardware.realsense")


def camera_info(intrinsics: StreamIntrinsics) -> CameraInfo:
    """Drake pinhole ``CameraInfo`` of a stream (distortion ignored)."""
    return CameraInfo(width=intrinsics.width, height=intrinsics.height, focal_x=intrinsics.fx,
                      focal_y=intrinsics.fy, center_x=intrinsics.ppx, center_y=intrinsics.ppy)


class RealSenseCamera(LeafSystem):
    """One RealSense camera as a Drake system; see the module docstring for its ports.

    ``X_WC``: pose of the colour camera in world [m] (default identity). ``stream``: an existing
    ``RealSenseStream`` (opened here if needed); by default one is made from ``config`` and
    opened now, so a missing device fails at build time with the connected serials listed.
    """

    def __init__(self, config: RealSenseConfig, X_WC: RigidTransform | None = None,
                 stream: RealSenseStream | None = None):
        super().__init__()
        self.config = config
        self.stream = stream if stream is not None else RealSenseStream(config)
        self.info: DeviceInfo = self.stream.open()
        self._X_WC = RigidTransform(X_WC) if X_WC is not None else RigidTransform()
        self._color_info = camera_info(self.info.color)
        self._depth_info = (self._color_info if config.align_to_color
                            else camera_info(self.info.depth))
        try:
            self._check_sizes()
        except RealSenseConfigError:
            self.stream.close()
            raise
        self._state = self.DeclareAbstractState(Value[object](empty_frame(config)))
        self.DeclarePeriodicUnrestrictedUpdateEvent(1.0 / config.fps, 0.0, self._update)
        self._declare_ports()

    def _check_sizes(self) -> None:
        c, color = self.config, self.info.color
        if (color.width, color.height) != (c.width, c.height):
            raise RealSenseConfigError(f"camera {c.name!r}: colour stream is {color.width}x"
                                       f"{color.height}, config asks {c.width}x{c.height}")

    def _declare_ports(self) -> None:
        name, c, d = self.config.name, self._color_info, self._depth_info
        self._ports = {
            f"{name}.rgb_image": self.DeclareAbstractOutputPort(
                f"{name}.rgb_image", lambda: Value[ImageRgba8U](ImageRgba8U(c.width(),
                                                                            c.height())),
                self._calc_rgb),
            f"{name}.depth_image_32f": self.DeclareAbstractOutputPort(
                f"{name}.depth_image_32f",
                lambda: Value[ImageDepth32F](ImageDepth32F(d.width(), d.height())),
                self._calc_depth),
            f"{name}.X_WC": self.DeclareAbstractOutputPort(
                f"{name}.X_WC", lambda: Value[RigidTransform](RigidTransform()),
                lambda context, output: output.set_value(self._X_WC)),
            f"{name}.camera_info": self.DeclareAbstractOutputPort(
                f"{name}.camera_info", lambda: Value[object](self._color_info),
                lambda context, output: output.set_value(self._color_info)),
            f"{name}.depth_camera_info": self.DeclareAbstractOutputPort(
                f"{name}.depth_camera_info", lambda: Value[object](self._depth_info),
                lambda context, output: output.set_value(self._depth_info)),
            f"{name}.frame_valid": self.DeclareVectorOutputPort(
                f"{name}.frame_valid", BasicVector(1), self._calc_valid),
        }

    def ports(self) -> dict:
        """``{port name: OutputPort}``, as ``station.twin.cameras.add_camera`` returns for the
        twin."""
        return dict(self._ports)

    @property
    def X_WC(self) -> RigidTransform:
        return RigidTransform(self._X_WC)

    def grab(self) -> FrameResult:
        """The next frameset, outside any simulator (see ``RealSenseStream.grab``)."""
        return self.stream.grab()

    def close(self) -> None:
        self.stream.close()

    def frame(self, context) -> FrameResult:
        """The frame held in ``context`` (the latest one the update pulled)."""
        return context.get_abstract_state(self._state).get_value()

    def _update(self, context, state) -> None:
        state.get_mutable_abstract_state(self._state).set_value(self.stream.grab())

    def _calc_rgb(self, context, output) -> None:
        rgb = self.frame(context).rgb
        image = output.get_mutable_value()
        image.resize(rgb.shape[1], rgb.shape[0])
        data = image.mutable_data
        data[:, :, :3] = rgb
        data[:, :, 3] = 255

    def _calc_depth(self, context, output) -> None:
        depth = self.frame(context).depth_m
        image = output.get_mutable_value()
        image.resize(depth.shape[1], depth.shape[0])
        image.mutable_data[:, :, 0] = depth

    def _calc_valid(self, context, output) -> None:
        output.SetFromVector(np.array([1.0 if self.frame(context).valid else 0.0]))
