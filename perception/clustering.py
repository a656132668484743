"""Euclidean clustering with a KD-tree: voxel binning, radius links, connected components."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from perception.config import ClusterConfig

__all__ = ["ClusterInfo", "describe_cluster", "euclidean_clusters"]


@dataclass(frozen=True)
class ClusterInfo:
    """One cluster: ``size`` (points = pixels of one depth image), ``centroid_W`` (3,) [m] and its
    world-frame axis-aligned bounds ``lower``/``upper`` (3,) [m]."""

    size: int
    centroid_W: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def describe_cluster(points_W: np.ndarray) -> ClusterInfo:
    return ClusterInfo(len(points_W), points_W.mean(axis=0), points_W.min(axis=0),
                       points_W.max(axis=0))


def _voxelise(points_W: np.ndarray, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """Centroids of the occupied voxels and each point's voxel index."""
    if voxel <= 0.0:
        return points_W, np.arange(len(points_W))
    keys = np.floor(points_W / voxel).astype(np.int64)
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    counts = np.bincount(inverse)
    centroids = np.stack([np.bincount(inverse, weights=points_W[:, k]) for k in range(3)],
                         axis=1) / counts[:, None]
    return centroids, inverse


def euclidean_clusters(points_W: np.ndarray, config: ClusterConfig) -> list[np.ndarray]:
    """Indices into ``points_W`` (N x 3) [m] of each cluster with >= ``min_points`` points,
    largest first (ties: lower first index first)."""
    if len(points_W) == 0:
        return []
    centroids, voxel_of_point = _voxelise(points_W, config.voxel)
    pairs = cKDTree(centroids).query_pairs(config.radius, output_type="ndarray")
    n = len(centroids)
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])),
                       shape=(n, n))
    _, voxel_label = connected_components(graph, directed=False)
    label = voxel_label[voxel_of_point]
    sizes = np.bincount(label)
    order = sorted((k for k in range(len(sizes)) if sizes[k] >= config.min_points),
                   key=lambda k: -sizes[k])
    members = np.argsort(label, kind="stable")
    starts = np.concatenate([[0], np.cumsum(sizes)])
    return [members[starts[k]:starts[k + 1]] for k in order]
