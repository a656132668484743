"""Synthetic partial views: ray-cast the visible surface of a mesh from a D435-like camera.

Used for training data instead of the twin's renderer (0.45 s/frame): a depth camera sees the
first surface along each ray, so the ray-cast hits over the object's silhouette are the points
the segmentation would return (minus the bottom ``table_margin``).
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from models.shape_completion.config import RayCastViewConfig


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """4x4 X_WC of an optical frame (z forward, x right, y down) at ``eye`` facing ``target``."""
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    X = np.eye(4)
    X[:3, 0], X[:3, 1], X[:3, 2], X[:3, 3] = x, np.cross(z, x), z, eye
    return X


def random_camera(target: np.ndarray, rng: np.random.Generator,
                  config: RayCastViewConfig = RayCastViewConfig()) -> np.ndarray:
    """X_WC at ``config.elevation``, a uniformly random azimuth, looking at ``target``."""
    azimuth = rng.uniform(0.0, 2.0 * np.pi)
    c = np.cos(config.elevation)
    direction = np.array([c * np.cos(azimuth), c * np.sin(azimuth), np.sin(config.elevation)])
    return look_at(target + config.distance * direction, target)


def random_pose(mesh: trimesh.Trimesh, rng: np.random.Generator) -> trimesh.Trimesh:
    """A copy rotated uniformly at random about its centroid, centroid at the origin."""
    posed = mesh.copy()
    posed.apply_translation(-posed.centroid)
    X = np.eye(4)
    X[:3, :3] = Rotation.random(random_state=rng.integers(2**31)).as_matrix()
    posed.apply_transform(X)
    return posed


def ray_cast_view(mesh_W: trimesh.Trimesh, X_WC: np.ndarray, rng: np.random.Generator,
                  config: RayCastViewConfig = RayCastViewConfig()) -> np.ndarray:
    """Visible surface points (N x 3 [m], world) of ``mesh_W`` seen from ``X_WC``."""
    centre = mesh_W.bounding_sphere.primitive.center
    radius = 1.05 * mesh_W.bounding_sphere.primitive.radius
    eye, R_WC = X_WC[:3, 3], X_WC[:3, :3]
    depth = float((centre - eye) @ R_WC[:, 2])
    s = np.linspace(-radius, radius, config.rays)
    u, v = np.meshgrid(s, s, indexing="ij")
    targets_C = np.stack([u.ravel(), v.ravel(), np.full(u.size, depth)], axis=1)
    targets_C[:, :2] += ((centre - eye) @ R_WC)[:2]
    directions = targets_C @ R_WC.T
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    origins = np.repeat(eye[None], len(directions), axis=0)
    hits, ray_index, _ = mesh_W.ray.intersects_location(origins, directions,
                                                        multiple_hits=False)
    if config.depth_noise > 0.0 and len(hits):
        hits = hits + directions[ray_index] * rng.normal(0.0, config.depth_noise,
                                                         (len(hits), 1))
    keep = hits[:, 2] > mesh_W.bounds[0, 2] + config.table_margin
    return hits[keep]
