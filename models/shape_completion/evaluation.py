"""Held-out evaluation: the network against the convex-hull and mirroring baselines."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import trimesh

from models.shape_completion.baselines import convex_hull_completion, mirror_completion
from models.shape_completion.config import RayCastViewConfig
from models.shape_completion.dataset import sample_view
from models.shape_completion.inference import VoxelShapeCompleter
from models.shape_completion.meshing import clip_below_plane
from models.shape_completion.metrics import chamfer_distance, mesh_iou

_log = logging.getLogger(__name__)

METHODS = ("network", "convex_hull", "mirror")


@dataclass(frozen=True)
class ViewScore:
    """Scores of one partial view of one object; dicts keyed by :data:`METHODS`."""

    name: str
    chamfer: dict[str, float]
    """[m]"""
    iou: dict[str, float]
    network_seconds: float
    total_seconds: float
    watertight: bool


def score_view(completer: VoxelShapeCompleter, name: str, mesh: trimesh.Trimesh,
               rng: np.random.Generator, view: RayCastViewConfig = RayCastViewConfig()
               ) -> ViewScore | None:
    """Complete one random view of ``mesh`` with every method; ``None`` if nothing visible."""
    sample = sample_view(mesh, rng, view, completer.config.grid)
    if sample is None:
        return None
    t0 = time.perf_counter()
    result = completer.complete(sample.points_W, sample.X_WC)
    total = time.perf_counter() - t0
    if result.mesh is None:
        _log.warning("%s: completion failed (%s)", name, result.status)
        return None
    meshes = {"network": result.mesh, "convex_hull": convex_hull_completion(sample.points_W),
              "mirror": mirror_completion(sample.points_W, sample.X_WC, completer.config.grid)}
    # The view's table is at the object's lowest point: every method is clipped to it, as
    # the trial clips to the fitted table plane.
    table = -float(sample.mesh_W.bounds[0, 2])
    meshes = {k: clip_below_plane(m, (0.0, 0.0, 1.0), table) for k, m in meshes.items()}
    chamfer = {k: chamfer_distance(m, sample.mesh_W) for k, m in meshes.items()}
    iou = {k: mesh_iou(m, sample.mesh_W, sample.frame) for k, m in meshes.items()}
    return ViewScore(name, chamfer, iou, result.timings["network"], total,
                     bool(result.mesh.is_watertight))


def summarize(scores: list[ViewScore]) -> dict[str, dict[str, float]]:
    """Mean Chamfer [mm] and IoU per method, plus timing [ms] means and medians."""
    out = {m: {"chamfer_mm": 1e3 * float(np.mean([s.chamfer[m] for s in scores])),
               "iou": float(np.mean([s.iou[m] for s in scores]))} for m in METHODS}
    out["timing_ms"] = {
        "network_median": 1e3 * float(np.median([s.network_seconds for s in scores])),
        "with_meshing_median": 1e3 * float(np.median([s.total_seconds for s in scores])),
        "n_views": float(len(scores)),
        "watertight_fraction": float(np.mean([s.watertight for s in scores]))}
    return out
