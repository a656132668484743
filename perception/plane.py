"""Seeded, vectorised RANSAC fit of the table plane with a least-squares refit.

The plane is ``normal . p + offset = 0`` in world, ``normal`` a unit vector pointing up (+z side
of world), so ``normal . p + offset`` is the height [m] of ``p`` above the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.config import RansacConfig

__all__ = ["Plane", "PlaneFit", "fit_table_plane"]


@dataclass(frozen=True)
class Plane:
    """``normal`` (3,) unit, pointing up; ``offset`` [m]: ``normal . p + offset = 0``."""

    normal: np.ndarray
    offset: float

    def height(self, points_W: np.ndarray) -> np.ndarray:
        """Signed distance [m] of each row of ``points_W`` above the plane."""
        return points_W @ self.normal + self.offset


@dataclass(frozen=True)
class PlaneFit:
    """``plane`` (None when no level plane has enough inliers) and its inlier count."""

    plane: Plane | None
    inliers: int
    candidates_tried: int


def _candidates(points: np.ndarray, config: RansacConfig, rng: np.random.Generator):
    """Normals (M x 3, up) and offsets (M,) of level planes through random point triples."""
    triples = points[rng.integers(0, len(points), size=(config.iterations, 3))]
    normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
    length = np.linalg.norm(normals, axis=1)
    ok = length > 1e-12
    normals = normals[ok] / length[ok, None]
    normals *= np.where(normals[:, 2] < 0.0, -1.0, 1.0)[:, None]
    level = normals[:, 2] >= np.cos(config.max_tilt)
    normals = normals[level]
    offsets = -np.einsum("ij,ij->i", normals, triples[ok][level, 0])
    return normals, offsets


def _refit(points: np.ndarray, plane: Plane, threshold: float) -> tuple[Plane, int]:
    """Least-squares plane (SVD) of the points within ``threshold`` of ``plane``."""
    inliers = points[np.abs(plane.height(points)) < threshold]
    if len(inliers) < 3:
        return plane, len(inliers)
    centroid = inliers.mean(axis=0)
    normal = np.linalg.svd(inliers - centroid, full_matrices=False)[2][2]
    normal = normal if normal[2] >= 0.0 else -normal
    refined = Plane(normal, float(-normal @ centroid))
    count = int(np.count_nonzero(np.abs(refined.height(points)) < threshold))
    return refined, count


def _subset(points: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    if len(points) <= count:
        return points
    return points[rng.choice(len(points), size=count, replace=False)]


def fit_table_plane(points_W: np.ndarray, config: RansacConfig,
                    rng: np.random.Generator) -> PlaneFit:
    """MSAC (RANSAC with the truncated squared distance as cost) over ``config.iterations``
    level candidates scored on a random subset of ``points_W`` (N x 3) [m], then least-squares
    refits on a larger random subset (one at ``threshold``, ``refits`` at
    ``refine_threshold``); ``inliers`` counts that subset's."""
    if len(points_W) < 3:
        return PlaneFit(None, 0, 0)
    scored = _subset(points_W, config.score_points, rng)
    normals, offsets = _candidates(scored, config, rng)
    if len(normals) == 0:
        return PlaneFit(None, 0, config.iterations)
    cost = np.minimum((scored @ normals.T + offsets) ** 2, config.threshold**2).sum(axis=0)
    best = int(np.argmin(cost))
    plane = Plane(normals[best], float(offsets[best]))
    refit = _subset(points_W, config.refit_points, rng)
    plane, inliers = _refit(refit, plane, config.threshold)
    for _ in range(config.refits):
        plane, inliers = _refit(refit, plane, config.refine_threshold)
    if inliers < config.min_inlier_fraction * len(refit) or \
            plane.normal[2] < np.cos(config.max_tilt):
        return PlaneFit(None, inliers, config.iterations)
    return PlaneFit(plane, inliers, config.iterations)
