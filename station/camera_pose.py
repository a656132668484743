"""Where the scenario puts a camera, with or without a twin: the prior pose ``X_WC`` of a
``CameraConfig`` (its ``X_PB`` on its base frame, then ``X_BC``) in a plant, the plant of the
scenario's directives alone (the cell's kinematics for hardware code, which has no twin), and the
two together. The twin's cameras (``station.twin.cameras``) render from this pose; the hardware
camera reports it as ``<camera>.X_WC``; calibration starts from it."""

from __future__ import annotations

from pydrake.math import RigidTransform
from pydrake.multibody.parsing import ModelDirectives, Parser, ProcessModelDirectives
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ScopedName

from cell.paths import add_project_packages
from station.errors import StationError

__all__ = ["configured_camera_pose", "scenario_camera_pose", "scenario_plant"]


def configured_camera_pose(plant, camera) -> RigidTransform:
    """X_WC of a ``CameraConfig`` as configured in the scenario (the prior, not calibrated):
    its ``X_PB`` on its base frame in ``plant`` (at the default context), then ``X_BC``."""
    context = plant.CreateDefaultContext()
    name = camera.X_PB.base_frame
    if not name or name == "world":
        frame = plant.world_frame()
    else:
        scoped = ScopedName.Parse(name)
        frame = plant.GetFrameByName(scoped.get_element(),
                                     plant.GetModelInstanceByName(scoped.get_namespace()))
    X_WP = frame.CalcPoseInWorld(context)
    return X_WP @ camera.X_PB.GetDeterministicValue() @ camera.X_BC.GetDeterministicValue()


def scenario_plant(scenario):
    """A finalized ``MultibodyPlant`` of the scenario's directives alone: the cell's kinematics
    (frames, forward kinematics of measured joints), for hardware code that has no twin."""
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    add_project_packages(parser)
    ProcessModelDirectives(ModelDirectives(directives=scenario.directives), parser)
    plant.Finalize()
    return plant


def scenario_camera_pose(scenario, camera: str = "camera0") -> RigidTransform:
    """X_WC of ``camera`` as the scenario configures it (a plant of its directives only)."""
    if camera not in scenario.cameras:
        raise StationError(f"the scenario has no camera {camera!r} (it has "
                           f"{', '.join(scenario.cameras) or 'none'})")
    return configured_camera_pose(scenario_plant(scenario), scenario.cameras[camera])
