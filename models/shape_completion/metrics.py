"""Completion metrics: Chamfer distance between surfaces and voxel IoU."""

from __future__ import annotations

import trimesh
from scipy.spatial import cKDTree

from models.shape_completion.voxels import GridFrame, voxel_iou, voxelize_mesh


def chamfer_distance(a: trimesh.Trimesh, b: trimesh.Trimesh, samples: int = 4000,
                     seed: int = 0) -> float:
    """Symmetric mean nearest-neighbour distance [m] between ``samples`` surface points each."""
    pa, _ = trimesh.sample.sample_surface(a, samples, seed=seed)
    pb, _ = trimesh.sample.sample_surface(b, samples, seed=seed + 1)
    d_ab, _ = cKDTree(pb).query(pa)
    d_ba, _ = cKDTree(pa).query(pb)
    return float(0.5 * (d_ab.mean() + d_ba.mean()))


def mesh_iou(mesh: trimesh.Trimesh, truth: trimesh.Trimesh, frame: GridFrame) -> float:
    """IoU of the two meshes' occupancies on the voxel centres of ``frame``."""
    return voxel_iou(voxelize_mesh(mesh, frame), voxelize_mesh(truth, frame))
