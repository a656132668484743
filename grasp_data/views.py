"""Rendered views of one object for training: the twin's own camera and the trial's perception.

Each view builds the simulated station with the object at a seeded random upright resting pose
(``trial.setup.place_object``, as trials place it) and the D435 moved to a random viewpoint
(``RenderedViewConfig``: distance, elevation, azimuth about the object), renders one frame
through the camera ports, and runs the trial's own perception on it (``trial.perception_stage``:
segmentation, the 256 x 256 RGB-D crop, shape completion clipped to the table), so training sees
exactly what a trial sees. The twin renders depth without noise, so the views have none either.
"""

from __future__ import annotations

import copy
import dataclasses
import logging
from dataclasses import dataclass

import numpy as np
import trimesh
from pydrake.common.schema import Rotation, Transform
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from grasp_data.config import RenderedViewConfig
from grasp_data.errors import GraspDataError
from perception.plane import Plane
from perception.twin import RENDER_TIME
from station.scenario import Scenario
from trial.perception_stage import capture_frame, estimate_object
from trial.setup import ObjectChoice, PlacementConfig, place_object

_log = logging.getLogger(__name__)
CAMERA_BODY = "d435::d435_link"


@dataclass
class View:
    """One view: status (``ok`` or perception's failure), X_WC (camera optical frame in world),
    X_WO (the object's true pose: centre-of-mass frame), the perception results (None unless
    ok): crop (S x S x 4 float32: RGB in [0, 1], depth [m]), crop_mask (S x S bool), mask
    (H x W bool, the full image), points_W (N x 3 segmented points [m]), completed mesh in the
    estimated frame Ô (world-aligned, at the completed mesh's centroid), X_WÔ and the table
    plane the segmentation fitted (world), which the trial gives its grasp source."""

    status: str
    X_WC: np.ndarray
    X_WO: np.ndarray
    crop: np.ndarray | None = None
    crop_mask: np.ndarray | None = None
    mask: np.ndarray | None = None
    points_W: np.ndarray | None = None
    completed: trimesh.Trimesh | None = None
    X_WOhat: np.ndarray | None = None
    table_plane: Plane | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def camera_body_pose(target: np.ndarray, distance: float, elevation: float,
                     azimuth: float) -> RigidTransform:
    """Pose of the D435 body (x forward, z up) ``distance`` [m] from ``target`` at ``elevation``
    [rad] above the horizontal and ``azimuth`` [rad] about the vertical from the world's -y
    axis, looking at ``target``."""
    direction = np.array([np.cos(elevation) * np.sin(azimuth),
                          -np.cos(elevation) * np.cos(azimuth), np.sin(elevation)])
    eye = np.asarray(target, dtype=float) + distance * direction
    x = -direction
    y = np.cross([0.0, 0.0, 1.0], x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    return RigidTransform(RotationMatrix(np.column_stack([x, y, z])), eye)


def with_camera_pose(scenario: Scenario, X_WB: RigidTransform) -> Scenario:
    """A copy of ``scenario`` with the D435 body welded at ``X_WB``."""
    rpy = np.degrees(RollPitchYaw(X_WB.rotation()).vector())
    pose = Transform(translation=X_WB.translation().tolist(),
                     rotation=Rotation(value=Rotation.Rpy(deg=rpy.tolist())))
    directives, found = [], False
    for d in scenario.directives:
        if d.add_weld is not None and d.add_weld.child == CAMERA_BODY:
            d = copy.deepcopy(d)  # pydrake's directive types: copy, then set the field
            d.add_weld.X_PC = pose
            found = True
        directives.append(d)
    if not found:
        raise GraspDataError(f"The scenario welds no {CAMERA_BODY}; views need the twin's "
                             "D435 (the default scenario's directives).")
    return dataclasses.replace(scenario, directives=directives)


def render_view(base: Scenario, choice: ObjectChoice, completer, rng: np.random.Generator,
                config: RenderedViewConfig = RenderedViewConfig(),
                placement: PlacementConfig = PlacementConfig()) -> View:
    """One view (module docstring) of ``choice``; ``completer`` a shape completer."""
    from station.scene_object import ObjectPlacementError
    from station.twin.runner import StationSimulation

    for attempt in range(config.placement_attempts):
        scenario = place_object(base, choice, rng, placement)
        X_WO = scenario.object.X_WO.GetDeterministicValue()
        X_WB = camera_body_pose(X_WO.translation(), rng.uniform(*config.distance),
                                np.radians(rng.uniform(*config.elevation_deg)),
                                np.radians(rng.uniform(*config.azimuth_deg)))
        try:
            sim = StationSimulation(with_camera_pose(scenario, X_WB))
            break
        except ObjectPlacementError as error:  # e.g. a large object over the board's edge
            if attempt + 1 == config.placement_attempts:
                raise
            _log.debug("%s: placement %d collides (%s); drawing another", choice.name,
                       attempt + 1, error)
    with sim:  # freed after the frame (station.twin.lifetime)
        sim.advance(RENDER_TIME)
        capture = capture_frame(sim)
    estimate = estimate_object(capture, completer)
    view = View(estimate.status, capture.X_WC, X_WO.GetAsMatrix4())
    if estimate.success:
        seg = estimate.segmentation
        view.crop, view.crop_mask, view.mask = seg.crop_rgbd, seg.crop_mask, seg.pixel_mask
        view.points_W = np.asarray(seg.points_W, dtype=np.float32)
        view.completed, view.X_WOhat = estimate.mesh_O, estimate.X_WO.GetAsMatrix4()
        view.table_plane = seg.plane
    else:
        _log.info("view of %s: %s", choice.name, estimate.status)
    return view
