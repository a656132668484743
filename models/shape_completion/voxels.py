"""The view-aligned voxel grid: its frame G, voxelisation of points and meshes.

G has the camera's axes (x right, y down, z = viewing direction) and its origin at the grid's
centre (see :class:`VoxelGridConfig`). Voxel ``(i, j, k)`` has its centre at
``p_G = ((i, j, k) + 0.5) * pitch - edge / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from models.shape_completion.config import VoxelGridConfig
from models.shape_completion.errors import CompletionInputError


@dataclass(frozen=True)
class GridFrame:
    """Pose of the grid frame G in world W and the grid's size."""

    R_WG: np.ndarray
    """3x3 rotation: the camera's optical axes in world."""
    p_WG: np.ndarray
    """Grid centre [m] in world."""
    config: VoxelGridConfig

    def to_grid(self, points_W: np.ndarray) -> np.ndarray:
        return (np.asarray(points_W, float) - self.p_WG) @ self.R_WG

    def to_world(self, points_G: np.ndarray) -> np.ndarray:
        return np.asarray(points_G, float) @ self.R_WG.T + self.p_WG

    @property
    def X_WG(self) -> np.ndarray:
        """4x4 pose of G in W."""
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = self.R_WG, self.p_WG
        return X


def check_points(points: np.ndarray, name: str = "points_W") -> np.ndarray:
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise CompletionInputError(f"{name} must be N x 3 [m], got shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise CompletionInputError(f"{name} contains NaN or inf")
    return points


def check_pose(X_WC: np.ndarray) -> np.ndarray:
    X = np.asarray(getattr(X_WC, "GetAsMatrix4", lambda: X_WC)(), dtype=float)
    if X.shape != (4, 4) or not np.allclose(X[:3, :3] @ X[:3, :3].T, np.eye(3), atol=1e-6):
        raise CompletionInputError(f"X_WC must be a 4x4 rigid transform, got {X!r}")
    return X


def grid_frame_from_view(points_W: np.ndarray, X_WC: np.ndarray,
                         config: VoxelGridConfig = VoxelGridConfig()) -> GridFrame:
    """The grid frame of an observation: camera axes, centre from the observed points."""
    points_W, X_WC = check_points(points_W), check_pose(X_WC)
    if len(points_W) < config.min_points:
        raise CompletionInputError(
            f"need at least {config.min_points} observed points, got {len(points_W)}")
    R_WC = X_WC[:3, :3]
    p_C = (points_W - X_WC[:3, 3]) @ R_WC
    lower, upper = p_C.min(axis=0), p_C.max(axis=0)
    centre_C = 0.5 * (lower + upper)
    in_plane = float(max(upper[0] - lower[0], upper[1] - lower[1]))
    centre_C[2] = max(centre_C[2], lower[2] + config.depth_fraction * in_plane)
    return GridFrame(R_WG=R_WC.copy(), p_WG=R_WC @ centre_C + X_WC[:3, 3], config=config)


def voxel_centres(config: VoxelGridConfig) -> np.ndarray:
    """(resolution^3) x 3 voxel centres [m] in G, C order (index i slowest)."""
    axis = (np.arange(config.resolution) + 0.5) * config.pitch - 0.5 * config.edge
    return np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)


def voxelize_points(points_W: np.ndarray, frame: GridFrame) -> np.ndarray:
    """Boolean occupancy (resolution^3) of the voxels holding at least one point."""
    cfg = frame.config
    index = np.floor((frame.to_grid(check_points(points_W)) + 0.5 * cfg.edge) / cfg.pitch)
    index = index.astype(np.int64)
    inside = np.all((index >= 0) & (index < cfg.resolution), axis=1)
    grid = np.zeros((cfg.resolution,) * 3, dtype=bool)
    grid[tuple(index[inside].T)] = True
    return grid


def voxelize_mesh(mesh_W: trimesh.Trimesh, frame: GridFrame) -> np.ndarray:
    """Boolean occupancy: voxel centres inside the (watertight) mesh."""
    cfg = frame.config
    mesh_G = mesh_W.copy()
    mesh_G.apply_transform(np.linalg.inv(frame.X_WG))
    centres = voxel_centres(cfg)
    lower, upper = mesh_G.bounds
    candidate = np.all((centres >= lower) & (centres <= upper), axis=1)
    occupancy = np.zeros(len(centres), dtype=bool)
    if candidate.any():
        occupancy[candidate] = mesh_G.contains(centres[candidate])
    return occupancy.reshape((cfg.resolution,) * 3)


def voxel_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boolean grids (1.0 when both are empty)."""
    union = np.logical_or(a, b).sum()
    return 1.0 if union == 0 else float(np.logical_and(a, b).sum() / union)
