"""Simulated cameras from ``CameraConfig``: an ``RgbdSensor`` attached to the config's base frame,
rendered by VTK (headless EGL works).

The images render on demand: reading a camera port renders the scene as it is at that moment,
and nothing renders while nobody reads (a trial reads the camera once). A sensor sampled at
``fps`` (``RgbdSensorDiscrete``) rendered every period through the whole simulation, which cost
about 40 % of the simulation's wall time at 10 Hz; ``fps`` stays the rate of the real camera
and of recordings. Readers that wait one camera period before reading (calibration) still get
a frame of the scene they waited for."""

from __future__ import annotations

import dataclasses

from pydrake.common.value import Value
from pydrake.geometry import MakeRenderEngineVtk, RenderEngineVtkParams
from pydrake.multibody.tree import ScopedName
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import RgbdSensor

from station.errors import StationError
from station.scenario import DepthNoiseConfig
from station.twin.depth_noise import DepthNoise

__all__ = ["CameraConfigError", "add_camera"]


class CameraConfigError(StationError):
    """A camera's config cannot be realised (unknown frame, unsupported renderer)."""


def _parent_frame(plant, name: str | None):
    if not name or name == "world":
        return plant.world_frame()
    scoped = ScopedName.Parse(name)
    if not scoped.get_namespace() or not plant.HasModelInstanceNamed(scoped.get_namespace()):
        raise CameraConfigError(f"camera base_frame {name!r}: expected '<model>::<frame>' with "
                                "a model of the scenario")
    instance = plant.GetModelInstanceByName(scoped.get_namespace())
    if not plant.HasFrameNamed(scoped.get_element(), instance):
        raise CameraConfigError(f"camera base_frame {name!r}: no such frame")
    return plant.GetFrameByName(scoped.get_element(), instance)


def add_camera(builder, plant, scene_graph, config, depth_noise: DepthNoiseConfig | None = None,
               random_seed: int = 0) -> dict:
    """Add one camera; returns its ports ``{port name: OutputPort}`` (see station.ports).

    ``depth_noise`` (enabled): the depth port carries the D435 noise of
    :mod:`station.twin.depth_noise`, seeded by its own seed and ``random_seed``."""
    if config.renderer_class not in ("", "RenderEngineVtk"):
        raise CameraConfigError(f"camera {config.name!r}: renderer_class "
                                f"{config.renderer_class!r} unsupported; valid: RenderEngineVtk")
    if not scene_graph.HasRenderer(config.renderer_name):
        scene_graph.AddRenderer(config.renderer_name, MakeRenderEngineVtk(RenderEngineVtkParams()))
    frame = _parent_frame(plant, config.X_PB.base_frame)
    X_FB = config.X_PB.GetDeterministicValue()
    X_PB = frame.GetFixedPoseInBodyFrame() @ X_FB
    parent = plant.GetBodyFrameIdOrThrow(frame.body().index())
    color, depth = config.MakeCameras()
    sensor = builder.AddNamedSystem(f"{config.name}.sensor",
                                    RgbdSensor(parent, X_PB, color, depth))
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    ports = {f"{config.name}.rgb_image": sensor.color_image_output_port(),
             f"{config.name}.X_WC": sensor.body_pose_in_world_output_port()}
    if config.depth:
        depth_port = sensor.depth_image_32F_output_port()
        # Always through DepthNoise: it adds the noise when enabled and, in any case, reads
        # the renderer's inf (nothing within range) as 0, the port contract's "no data".
        depth_noise = depth_noise or DepthNoiseConfig(enabled=False)
        seeded = dataclasses.replace(depth_noise,
                                     seed=depth_noise.seed * 1_000_003 + random_seed)
        noise = builder.AddNamedSystem(f"{config.name}.depth_noise",
                                       DepthNoise(config.name, seeded))
        builder.Connect(depth_port, noise.get_input_port())
        depth_port = noise.get_output_port()
        ports[f"{config.name}.depth_image_32f"] = depth_port
    if config.label:
        ports[f"sim.{config.name}.label_image"] = sensor.label_image_output_port()
    info = builder.AddNamedSystem(f"{config.name}.info", CameraInfoSource(
        config.name, color.core().intrinsics(), depth.core().intrinsics()))
    ports.update(info.ports())
    return ports


class CameraInfoSource(LeafSystem):
    """The intrinsics (``CameraInfo``, as ``Value[object]`` like the RealSense system) of the
    colour and depth images, and ``frame_valid`` (always 1.0: rendered frames are complete)."""

    def __init__(self, name: str, color_info, depth_info) -> None:
        super().__init__()
        self._ports = {
            f"{name}.camera_info": self.DeclareAbstractOutputPort(
                f"{name}.camera_info", lambda: Value[object](color_info),
                lambda context, out: out.set_value(color_info)),
            f"{name}.depth_camera_info": self.DeclareAbstractOutputPort(
                f"{name}.depth_camera_info", lambda: Value[object](depth_info),
                lambda context, out: out.set_value(depth_info)),
            f"{name}.frame_valid": self.DeclareVectorOutputPort(
                f"{name}.frame_valid", 1, lambda context, out: out.SetFromVector([1.0])),
        }

    def ports(self) -> dict:
        return dict(self._ports)
