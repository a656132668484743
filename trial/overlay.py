"""What the trial believed, drawn beside what the twin simulated (the Meshcat recording of
``apps/run_grasp_trial.py --record`` / ``--artifacts``):

- ``/trial/completed_mesh``: the completed mesh at the estimated pose (translucent orange), next
  to the true object the visualizer draws;
- ``/trial/candidates/rank_<k>``: the hand of the ``top`` first-ranked candidates at their
  closed postures (after close-hand), as surface points: the executed one green and larger, the
  others grey.

Objects set on the Meshcat scene this way are part of its static HTML, so they stay in the
recording after the animation of the simulation.
"""

from __future__ import annotations

import logging

import numpy as np

__all__ = ["OVERLAY_PATH", "draw_trial_overlay"]

_log = logging.getLogger(__name__)

OVERLAY_PATH = "/trial"
EXECUTED_RGBA = (0.1, 0.8, 0.2, 1.0)
OTHER_RGBA = (0.55, 0.55, 0.55, 0.6)
MESH_RGBA = (1.0, 0.55, 0.1, 0.45)


def draw_trial_overlay(meshcat, result, hand, top: int = 5) -> int:
    """Draw ``result``'s (``trial.run.TrialResult``) estimate and candidates; the number of
    candidate hands drawn. Nothing is drawn for what the trial did not reach."""
    from pydrake.geometry import Rgba, SurfaceTriangle, TriangleSurfaceMesh
    from pydrake.math import RigidTransform
    from pydrake.perception import BaseField, Fields, PointCloud

    meshcat.Delete(OVERLAY_PATH)
    estimate = result.estimate
    if estimate is None or estimate.mesh_O is None:
        return 0
    X_WO = estimate.X_WO
    mesh = estimate.mesh_O
    triangles = [SurfaceTriangle(int(a), int(b), int(c)) for a, b, c in mesh.faces]
    meshcat.SetObject(f"{OVERLAY_PATH}/completed_mesh",
                      TriangleSurfaceMesh(triangles, np.asarray(mesh.vertices, float)),
                      Rgba(*MESH_RGBA))
    meshcat.SetTransform(f"{OVERLAY_PATH}/completed_mesh", X_WO)
    ranked, candidates = result.ranked, result.candidates
    if ranked is None or candidates is None or hand is None or len(ranked.order) == 0:
        return 0
    executed = None if result.plan is None else result.plan.chosen_index
    shown = list(ranked.order[:top])
    if executed is not None and executed not in shown:
        shown.append(executed)
    poses = hand.link_poses(candidates.X_OH[shown], ranked.q_grasp[shown])
    points_O = hand.surface_points(poses)
    X = X_WO.GetAsMatrix4()
    for index, points in zip(shown, points_O, strict=True):
        points_W = points @ X[:3, :3].T + X[:3, 3]
        cloud = PointCloud(len(points_W), Fields(BaseField.kXYZs))
        cloud.mutable_xyzs()[:] = points_W.T
        is_executed = index == executed
        rank = int(np.flatnonzero(ranked.order == index)[0])
        name = f"{OVERLAY_PATH}/candidates/rank_{rank}" + ("_executed" if is_executed else "")
        meshcat.SetObject(name, cloud, point_size=0.004 if is_executed else 0.002,
                          rgba=Rgba(*(EXECUTED_RGBA if is_executed else OTHER_RGBA)))
        meshcat.SetTransform(name, RigidTransform())
    _log.info("overlay: completed mesh and %d candidate hands%s", len(shown),
              "" if executed is None else f" (executed: candidate {executed})")
    return len(shown)
