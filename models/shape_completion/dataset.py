"""Training samples: (observed occupancy, full occupancy) pairs from synthetic partial views.

Samples are stored bit-packed (``np.packbits`` of the C-ordered R^3 grid) in a compressed npz
with keys ``inputs``, ``targets`` (N x R^3/8 uint8), ``object_index`` (N), ``object_names``,
``resolution``, ``edge`` [m] and ``seed``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from models.shape_completion.config import RayCastViewConfig, VoxelGridConfig
from models.shape_completion.errors import CompletionInputError
from models.shape_completion.views import random_camera, random_pose, ray_cast_view
from models.shape_completion.voxels import (
    GridFrame,
    grid_frame_from_view,
    voxelize_mesh,
    voxelize_points,
)

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PartialView:
    """One synthetic observation of a posed mesh."""

    mesh_W: trimesh.Trimesh
    points_W: np.ndarray
    X_WC: np.ndarray
    frame: GridFrame


def sample_view(mesh: trimesh.Trimesh, rng: np.random.Generator,
                view: RayCastViewConfig = RayCastViewConfig(),
                grid: VoxelGridConfig = VoxelGridConfig()) -> PartialView | None:
    """A random pose and camera; ``None`` when too few points are visible."""
    mesh_W = random_pose(mesh, rng)
    X_WC = random_camera(np.zeros(3), rng, view)
    points_W = ray_cast_view(mesh_W, X_WC, rng, view)
    if len(points_W) < grid.min_points:
        return None
    return PartialView(mesh_W, points_W, X_WC, grid_frame_from_view(points_W, X_WC, grid))


def object_samples(obj_path: str, n_views: int, seed: int,
                   view: RayCastViewConfig = RayCastViewConfig(),
                   grid: VoxelGridConfig = VoxelGridConfig()) -> tuple[np.ndarray, np.ndarray]:
    """``n_views`` packed (inputs, targets) of one mesh file, seeded by ``seed``."""
    return mesh_samples(trimesh.load(obj_path, force="mesh"), n_views, seed, view, grid,
                        obj_path)


def mesh_samples(mesh: trimesh.Trimesh, n_views: int, seed: int,
                 view: RayCastViewConfig = RayCastViewConfig(),
                 grid: VoxelGridConfig = VoxelGridConfig(), label: str = "mesh"
                 ) -> tuple[np.ndarray, np.ndarray]:
    """``n_views`` packed (inputs, targets) of one mesh, seeded by ``seed``."""
    rng = np.random.default_rng(seed)
    inputs, targets = [], []
    for _ in range(n_views):
        sample = sample_view(mesh, rng, view, grid)
        if sample is None:
            continue
        inputs.append(np.packbits(voxelize_points(sample.points_W, sample.frame)))
        targets.append(np.packbits(voxelize_mesh(sample.mesh_W, sample.frame)))
    if not inputs:
        _log.warning("no usable view of %s", label)
        n = grid.resolution**3 // 8
        return np.zeros((0, n), np.uint8), np.zeros((0, n), np.uint8)
    return np.stack(inputs), np.stack(targets)


def save_samples(path: Path, inputs: np.ndarray, targets: np.ndarray, object_index: np.ndarray,
                 object_names: list[str], grid: VoxelGridConfig, seed: int) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, inputs=inputs, targets=targets, object_index=object_index,
                        object_names=np.array(object_names), resolution=grid.resolution,
                        edge=grid.edge, seed=seed)
    return path


def load_samples(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a sample file, with ``inputs``/``targets`` unpacked to bool N x R x R x R."""
    path = Path(path)
    if not path.is_file():
        raise CompletionInputError(f"no sample file at {path}; run apps/make_completion_data.py")
    with np.load(path) as data:
        out = {k: data[k] for k in data.files}
    r = int(out["resolution"])
    for key in ("inputs", "targets"):
        out[key] = np.unpackbits(out[key], axis=1)[:, : r**3].astype(bool).reshape(-1, r, r, r)
    return out
