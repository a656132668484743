"""Occupancy grid -> watertight triangle mesh in world (marching cubes on a padded grid)."""

from __future__ import annotations

import numpy as np
import trimesh
from skimage.measure import marching_cubes

from models.shape_completion.errors import CompletionInputError
from models.shape_completion.voxels import GridFrame


def grid_to_mesh(values: np.ndarray, frame: GridFrame, level: float = 0.5) -> trimesh.Trimesh:
    """The ``level`` iso-surface of ``values`` (R^3, e.g. probabilities) in world, watertight.

    The grid is padded with one layer of zeros so every surface closes; only the largest
    connected component is kept and faces are oriented outward (positive volume). Raises
    :class:`CompletionInputError` when no voxel reaches ``level``.
    """
    cfg = frame.config
    values = np.asarray(values, dtype=np.float32)
    if values.shape != (cfg.resolution,) * 3:
        raise CompletionInputError(f"grid must be {(cfg.resolution,) * 3}, got {values.shape}")
    if not (values > level).any():
        raise CompletionInputError(f"no voxel above the iso-level {level}")
    padded = np.pad(values, 1, constant_values=0.0)
    verts, faces, _, _ = marching_cubes(padded, level=level)
    verts_G = (verts - 1.0 + 0.5) * cfg.pitch - 0.5 * cfg.edge
    mesh = trimesh.Trimesh(frame.to_world(verts_G), faces, process=True)
    parts = mesh.split(only_watertight=False)
    if len(parts) > 1:
        mesh = max(parts, key=lambda m: abs(m.volume) if m.is_watertight else 0.0)
    if mesh.volume < 0.0:
        mesh.invert()
    return mesh


def clip_below_plane(mesh: trimesh.Trimesh, normal, offset: float,
                     size: float = 2.0) -> trimesh.Trimesh:
    """The part of a watertight ``mesh`` on or above the plane ``normal . p + offset = 0``
    (``normal`` pointing up, e.g. the table the segmentation fitted), still watertight: an
    exact boolean intersection with a ``size`` [m] cube whose lower face lies on the plane.
    Returns ``mesh`` itself when nothing is below; raises :class:`CompletionInputError` when
    nothing is above."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    height = np.asarray(mesh.vertices) @ n + float(offset)
    if height.min() >= 0.0:
        return mesh
    if height.max() <= 0.0:
        raise CompletionInputError("the completed mesh lies entirely below the table plane")
    z = np.array([0.0, 0.0, 1.0])
    axis, cos = np.cross(z, n), float(np.dot(z, n))
    R = np.eye(3) if np.linalg.norm(axis) < 1e-12 else trimesh.transformations.rotation_matrix(
        np.arctan2(np.linalg.norm(axis), cos), axis)[:3, :3]
    half = trimesh.creation.box((size, size, size))
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = -float(offset) * n + 0.5 * size * n + (mesh.centroid - (mesh.centroid @ n) * n)
    half.apply_transform(X)
    clipped = trimesh.boolean.intersection([mesh, half], engine="manifold")
    if clipped.volume < 0.0:
        clipped.invert()
    return clipped
