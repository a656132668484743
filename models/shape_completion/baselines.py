"""Baselines: the partial cloud's convex hull, and mirroring about the view-normal plane."""

from __future__ import annotations

import numpy as np
import trimesh

from models.shape_completion.config import VoxelGridConfig
from models.shape_completion.voxels import check_points, grid_frame_from_view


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
