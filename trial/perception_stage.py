"""The trial's view of the object: capture one RGB-D frame through the camera ports, segment
the object, complete its shape, and give it an object frame O (origin at the completed mesh's
centroid, axes along the world's); the completed mesh is clipped to the table plane the
segmentation fitted (nothing of it below the table). ``oracle_estimate`` replaces all of that
by the twin's ground truth (debugging only; trials using it are logged as such)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
import trimesh
from pydrake.math import RigidTransform

from models.shape_completion.errors import CompletionInputError
from models.shape_completion.inference import CompletionResult, ShapeCompleter
from models.shape_completion.meshing import clip_below_plane
from perception import SegmentationConfig, SegmentationResult, segment_object
from station.protocols import SimulatedStationRunner, StationRunner
from station.scenario import ObjectConfig

__all__ = ["Capture", "ObjectEstimate", "capture_frame", "estimate_object", "oracle_estimate",
           "true_object_mesh"]

LOGGER = logging.getLogger(__name__)


@dataclass
class Capture:
    rgb: np.ndarray
    """H x W x 4 uint8 (RGBA) as the port gives it."""
    depth: np.ndarray
    """H x W float32 [m] (0 or inf where invalid)."""
    K: np.ndarray
    """3 x 3 depth intrinsics [px]."""
    X_WC: np.ndarray
    """4 x 4 camera pose in world (the calibration the station reports)."""
    valid: bool
    """``camera.frame_valid``."""


@dataclass
class ObjectEstimate:
    success: bool
    status: str
    """``ok``, ``segmentation: <status>``, ``completion: <status>``, ``invalid_frame``."""
    mesh_O: trimesh.Trimesh | None = None
    """Completed surface in the estimated object frame O [m]."""
    X_WO: RigidTransform | None = None
    segmentation: SegmentationResult | None = None
    completion: CompletionResult | None = None
    oracle: bool = False
    timings: dict[str, float] = field(default_factory=dict)
    """[s] ``segmentation``, ``completion``."""


def capture_frame(sim: StationRunner, camera: str = "camera0") -> Capture:
    """Read one frame from the ``camera.*`` ports (rendered on demand in the twin)."""
    depth = np.array(sim.read(f"{camera}.depth_image_32f").data[:, :, 0])
    rgb = np.array(sim.read(f"{camera}.rgb_image").data)
    K = np.asarray(sim.read(f"{camera}.depth_camera_info").intrinsic_matrix())
    X_WC = sim.read(f"{camera}.X_WC").GetAsMatrix4()
    valid = bool(np.asarray(sim.read(f"{camera}.frame_valid")).reshape(-1)[0] > 0.5)
    return Capture(rgb, depth, K, X_WC, valid)


def _framed(mesh_W: trimesh.Trimesh) -> tuple[trimesh.Trimesh, RigidTransform]:
    centre = np.asarray(mesh_W.centroid, dtype=float)
    mesh_O = trimesh.Trimesh(np.asarray(mesh_W.vertices) - centre, np.asarray(mesh_W.faces),
                             process=False)
    return mesh_O, RigidTransform(centre)


def estimate_object(capture: Capture, completer: ShapeCompleter,
                    config: SegmentationConfig | None = None) -> ObjectEstimate:
    """Segment and complete the object seen in ``capture``."""
    if not capture.valid:
        return ObjectEstimate(False, "invalid_frame")
    start = time.perf_counter()
    seg = segment_object(capture.depth, capture.K, capture.X_WC, capture.rgb[..., :3], config)
    timings = {"segmentation": time.perf_counter() - start}
    if not seg.success:
        detail = f" ({seg.detail})" if seg.detail else ""
        return ObjectEstimate(False, f"segmentation: {seg.status}{detail}", segmentation=seg,
                              timings=timings)
    start = time.perf_counter()
    completion = completer.complete(seg.points_W, capture.X_WC)
    timings["completion"] = time.perf_counter() - start
    if not completion.success:
        return ObjectEstimate(False, f"completion: {completion.status}", segmentation=seg,
                              completion=completion, timings=timings)
    try:  # the object stands on the table: no volume below its plane
        mesh_W = clip_below_plane(completion.mesh, seg.plane.normal, seg.plane.offset)
    except CompletionInputError as error:
        return ObjectEstimate(False, f"completion: {error}", segmentation=seg,
                              completion=completion, timings=timings)
    timings["completion"] = time.perf_counter() - start
    mesh_O, X_WO = _framed(mesh_W)
    LOGGER.info("object estimate: %d points, completed %d vertices, extents %s m",
                len(seg.points_W), len(mesh_O.vertices), np.round(mesh_O.extents, 3))
    return ObjectEstimate(True, "ok", mesh_O, X_WO, seg, completion, False, timings)


def true_object_mesh(object_config) -> trimesh.Trimesh:
    """The scenario object's mesh in its body frame (``station.scenario.ObjectConfig``)."""
    from objects import find_object
    from objects.primitives import primitive_mesh, primitive_spec

    if object_config.set == "primitives":
        return primitive_mesh(primitive_spec(object_config.name))
    record = find_object(object_config.name, object_config.resolved_root(),
                         set_name=object_config.set)
    return trimesh.load(record.obj_path, force="mesh")


def oracle_estimate(sim: SimulatedStationRunner, object_config: ObjectConfig) -> ObjectEstimate:
    """Ground truth: the scenario object's mesh placed by ``sim.object_pose`` (debugging
    only: it reads a ``sim.`` port)."""
    mesh = true_object_mesh(object_config)
    X_WObj = sim.object_pose()
    mesh_W = mesh.copy()
    mesh_W.apply_transform(X_WObj.GetAsMatrix4())
    mesh_O, X_WO = _framed(mesh_W)
    return ObjectEstimate(True, "ok", mesh_O, X_WO, oracle=True)
