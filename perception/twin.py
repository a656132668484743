"""Simulation-only helpers for tests and benchmarks of the segmentation: render one frame of the
twin (``camera0`` ports plus the ground-truth ``sim.camera0.label_image``), seeded resting poses
on the table, and precision/recall of a mask against the label image.

Nothing here may be used on a hardware code path (it reads ``sim.*`` ports).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "TwinFrame",
    "label_precision_recall",
    "object_vertices",
    "render_twin_frame",
    "resting_pose_yaml",
]

RENDER_TIME = 1.0e-4
"""[s] simulated before reading the cameras: their zero-order holds sample at t = 0."""


@dataclass(frozen=True)
class TwinFrame:
    """One rendered frame: ``depth`` H x W [m] (inf = nothing), ``rgb`` H x W x 4 uint8,
    ``label`` H x W int (plant body index), ``K`` 3x3 [px], ``X_WC`` 4x4, ``object_label`` (the
    object's body index, None without object), ``robot_boxes`` (from the robot's pose)."""

    depth: np.ndarray
    rgb: np.ndarray
    label: np.ndarray
    K: np.ndarray
    X_WC: np.ndarray
    object_label: int | None
    robot_boxes: tuple = ()


def _hand_over_object(sim, scenario, clearance: float) -> None:
    from motion.setup import pose_hand_over_object
    from perception.errors import PerceptionError

    ik = pose_hand_over_object(sim, scenario, clearance=clearance)
    if not ik.success:
        raise PerceptionError(f"IK found no arm pose with the palm {clearance} m over the "
                              f"object ({ik.status})")


def render_twin_frame(scenario, camera: str = "camera0",
                      hand_clearance: float | None = None) -> TwinFrame:
    """Build the twin for ``scenario``, optionally teleport the arm so the palm is
    ``hand_clearance`` [m] above the object (robot in view), and render ``camera``."""
    from perception.robot_boxes import robot_exclusion_boxes
    from station.twin.runner import StationSimulation

    with StationSimulation(scenario) as sim:  # freed after the frame (station.twin.lifetime)
        if hand_clearance is not None:
            _hand_over_object(sim, scenario, hand_clearance)
        sim.advance(RENDER_TIME)
        config = scenario.cameras[camera]
        K = np.asarray(config.MakeCameras()[1].core().intrinsics().intrinsic_matrix())
        object_label = None
        if scenario.object is not None:
            object_label = int(sim.plant.GetBodyByName(scenario.object.name).index())
        scene_graph = sim.station.GetSubsystemByName("scene_graph")
        query = scene_graph.get_query_output_port().Eval(
            scene_graph.GetMyContextFromRoot(sim.context))
        return TwinFrame(
            depth=np.array(sim.read(f"{camera}.depth_image_32f").data[:, :, 0]),
            rgb=np.array(sim.read(f"{camera}.rgb_image").data),
            label=np.array(sim.read(f"sim.{camera}.label_image").data[:, :, 0]).astype(int),
            K=K, X_WC=sim.read(f"{camera}.X_WC").GetAsMatrix4(), object_label=object_label,
            robot_boxes=robot_exclusion_boxes(sim.plant, query))


KEEP_OUT_GAP = 0.005
"""[m] gap kept between an object's footprint and a keep-out rectangle."""


def resting_pose(vertices_O: np.ndarray, rng: np.random.Generator, x=(0.56, 0.70),
                 y=(-0.10, 0.15), lying: bool = False, clearance: float = 5.0e-4,
                 table_z: float = 0.0, keep_out=()):
    """X_WO (``RigidTransform``) placing a mesh (vertices in the object frame [m]) with its
    lowest vertex ``clearance`` [m] above the table at ``table_z`` [m]: uniform yaw, then x,
    y [m]; with ``lying`` first turned 90 deg about x (a cylinder or box on its side).
    ``keep_out``: (x0, x1, y0, y1) rectangles of the table [m] (e.g. the calibration board)
    that the object's footprint must clear by ``KEEP_OUT_GAP``: a footprint that overlaps one
    is moved the shortest way out of it (a large object drawn next to the board lies beside
    it, no longer on it); the draws are the same either way."""
    from pydrake.math import RigidTransform, RotationMatrix

    yaw = rng.uniform(-np.pi, np.pi)
    R = RotationMatrix.MakeZRotation(yaw)
    if lying:
        R = R @ RotationMatrix.MakeXRotation(np.pi / 2)
    turned = vertices_O @ R.matrix().T
    z = table_z + clearance - float(np.min(turned[:, 2]))
    p = np.array([rng.uniform(*x), rng.uniform(*y)])
    for x0, x1, y0, y1 in keep_out:
        lo, hi = turned[:, :2].min(axis=0) + p, turned[:, :2].max(axis=0) + p
        g = KEEP_OUT_GAP
        if lo[0] >= x1 + g or hi[0] <= x0 - g or lo[1] >= y1 + g or hi[1] <= y0 - g:
            continue
        pushes = [np.array([x1 + g - lo[0], 0.0]), np.array([x0 - g - hi[0], 0.0]),
                  np.array([0.0, y1 + g - lo[1]]), np.array([0.0, y0 - g - hi[1]])]
        p = p + min(pushes, key=lambda d: float(np.abs(d).sum()))
    return RigidTransform(R, [float(p[0]), float(p[1]), z])


def resting_pose_yaml(vertices_O: np.ndarray, rng: np.random.Generator, x=(0.56, 0.70),
                      y=(-0.10, 0.15), lying: bool = False, clearance: float = 5.0e-4) -> str:
    """:func:`resting_pose` as YAML (a ``Transform``), for inline scenarios."""
    from pydrake.math import RollPitchYaw

    X = resting_pose(vertices_O, rng, x, y, lying, clearance)
    p, rpy = X.translation(), np.rad2deg(RollPitchYaw(X.rotation()).vector())
    return (f"{{translation: [{p[0]:.5f}, {p[1]:.5f}, {p[2]:.5f}], "
            f"rotation: !Rpy {{deg: [{rpy[0]:.4f}, {rpy[1]:.4f}, {rpy[2]:.4f}]}}}}")


def label_precision_recall(mask: np.ndarray, label: np.ndarray, object_label: int,
                           valid: np.ndarray) -> tuple[float, float]:
    """Pixel precision and recall of ``mask`` against ``label == object_label``, both
    restricted to ``valid`` depth pixels."""
    truth = (label == object_label) & valid
    predicted = mask & valid
    hits = np.count_nonzero(truth & predicted)
    precision = hits / max(np.count_nonzero(predicted), 1)
    recall = hits / max(np.count_nonzero(truth), 1)
    return precision, recall


def object_vertices(record) -> np.ndarray:
    """Vertices (N x 3) [m] of an object's visual mesh in its frame."""
    import trimesh

    return np.asarray(trimesh.load(record.root / record.obj, force="mesh").vertices)
