"""Baselines: the partial cloud's convex hull, and mirroring about the view-normal plane."""

from __future__ import annotations

import time

import numpy as np
import trimesh

from models.shape_completion.config import VoxelGridConfig
from models.shape_completion.errors import CompletionInputError
from models.shape_completion.inference import CompletionResult, VoxelShapeCompleter
from models.shape_completion.voxels import check_points, check_pose, grid_frame_from_view


def convex_hull_completion(points_W: np.ndarray) -> trimesh.Trimesh:
    """The convex hull [m, world] of the observed points."""
    return trimesh.convex.convex_hull(check_points(points_W))


def mirror_points(points_W: np.ndarray, X_WC: np.ndarray,
                  config: VoxelGridConfig = VoxelGridConfig()) -> np.ndarray:
    """Observed points plus their reflection about the plane through the object centre
    (the grid centre of :func:`grid_frame_from_view`) perpendicular to the viewing direction."""
    frame = grid_frame_from_view(points_W, X_WC, config)
    p_G = frame.to_grid(points_W)
    mirrored = p_G * np.array([1.0, 1.0, -1.0])
    return frame.to_world(np.concatenate([p_G, mirrored]))


def mirror_completion(points_W: np.ndarray, X_WC: np.ndarray,
                      config: VoxelGridConfig = VoxelGridConfig()) -> trimesh.Trimesh:
    """Convex hull of the observed plus mirrored points."""
    return trimesh.convex.convex_hull(mirror_points(points_W, X_WC, config))


class HullCompleter:
    """The baselines as :class:`models.shape_completion.ShapeCompleter`\\ s: ``convex_hull``
    (the observed points' hull) or ``mirror`` (hull of the points and their reflection about
    the view-normal plane through the object's centre)."""

    METHODS = ("convex_hull", "mirror")

    def __init__(self, method: str, config: VoxelGridConfig = VoxelGridConfig()):
        if method not in self.METHODS:
            raise CompletionInputError(f"unknown baseline {method!r}; valid: "
                                       f"{', '.join(self.METHODS)}")
        self.method, self.grid = method, config
        self.name = method

    def complete(self, points_W: np.ndarray, X_WC: np.ndarray) -> CompletionResult:
        start = time.perf_counter()
        points_W, X_WC = check_points(points_W), check_pose(X_WC)
        if len(points_W) < max(4, self.grid.min_points):
            return CompletionResult(False, "too_few_points")
        mesh = (convex_hull_completion(points_W) if self.method == "convex_hull"
                else mirror_completion(points_W, X_WC, self.grid))
        status = "ok" if mesh.is_watertight and mesh.volume > 0 else "not_watertight"
        return CompletionResult(status == "ok", status, mesh,
                                timings={"total": time.perf_counter() - start})


COMPLETION_METHODS = ("network", "convex_hull", "mirror")
DEFAULT_COMPLETION = "network"
"""The trial's completion unless one is asked for (``--completion``): the method best on both
Chamfer and IoU pooled over the YCB and EGAD-like test sets in ``benchmarks/bench_completion.py``
(``models/checkpoints/shape_completion.md``; the convex hull is better on box-shaped objects)."""


def make_completer(method: str = DEFAULT_COMPLETION, checkpoint=None):
    """The :class:`ShapeCompleter` called ``method`` (:data:`COMPLETION_METHODS`); ``network``
    loads ``checkpoint`` (default the committed one)."""
    if method == "network":
        return (VoxelShapeCompleter.from_checkpoint() if checkpoint is None
                else VoxelShapeCompleter.from_checkpoint(checkpoint))
    if method in HullCompleter.METHODS:
        return HullCompleter(method)
    raise CompletionInputError(f"unknown completion {method!r}; valid: "
                               f"{', '.join(COMPLETION_METHODS)}")
