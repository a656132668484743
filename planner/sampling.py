"""Simple grasp candidates: the palm facing the object at sampled surface points.

Used by benchmarks and tests as a reproducible stream of realistic, unranked grasps (not a
planner): approach along the inward surface normal at an area-uniform random surface point,
palm ``standoff`` away, random roll about the approach axis, random spread, open fingers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh


@dataclass(frozen=True)
class ApproachSamplerConfig:
    """standoff: palm-to-surface distance range [m]; spread: range [rad]."""

    standoff: tuple[float, float] = (0.005, 0.03)
    spread: tuple[float, float] = (0.0, 1.6)


def surface_approach_grasps(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator,
                            config: ApproachSamplerConfig = ApproachSamplerConfig()
                            ) -> tuple[np.ndarray, np.ndarray]:
    """(N x 4 x 4 X_OH, N x 7 q) candidates around ``mesh`` (object frame)."""
    points, faces = trimesh.sample.sample_surface(mesh, n, seed=int(rng.integers(2**31)))
    normals = mesh.face_normals[faces]
    z = -normals
    helper = np.where(np.abs(z[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    roll = rng.uniform(0, 2 * np.pi, n)[:, None]
    x, y = np.cos(roll) * x + np.sin(roll) * y, -np.sin(roll) * x + np.cos(roll) * y
    X = np.tile(np.eye(4), (n, 1, 1))
    X[:, :3, 0], X[:, :3, 1], X[:, :3, 2] = x, y, z
    X[:, :3, 3] = points + normals * rng.uniform(*config.standoff, n)[:, None]
    q = np.zeros((n, 7))
    q[:, 0] = rng.uniform(*config.spread, n)
    return X, q
