"""Distances of a posed hand's surface samples to an object, queried coarse to fine.

Each link's samples are grouped in clusters (:class:`planner.hand.LinkClusters`); the cluster
centres are queried first, and since a sample is no farther than its cluster's radius from the
centre, ``d(centre) - radius`` bounds the distances of all its members from below (the grid
distance is treated as a distance, as the close-hand sweep does everywhere). Only links whose
bound is within ``threshold`` have their samples queried, so links far from the object cost a
few queries instead of hundreds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.hand import PlannerHand
from planner.sdf_grid import ObjectSdf


@dataclass(frozen=True)
class LinkSamples:
    """The queried samples of one link: rows (grasp indices, n) and the grid distances (n x P,
    +inf for samples of clusters that were farther than the threshold)."""

    rows: np.ndarray
    distance: np.ndarray


@dataclass(frozen=True)
class SampleDistances:
    """Per grasp and link (B x L): ``minimum`` the smallest grid distance of the link's samples
    where it is within the threshold (``near``), else the clusters' lower bound (> threshold);
    per link the queried samples."""

    minimum: np.ndarray
    near: np.ndarray
    links: tuple[LinkSamples, ...]


def transform_points(X: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (P x 3 shared, or n x P x 3) by n poses X (n x 4 x 4) -> n x P x 3."""
    return np.matmul(points, X[:, :3, :3].transpose(0, 2, 1)) + X[:, None, :3, 3]


def masked_distances(sdf: ObjectSdf, X: np.ndarray, points: np.ndarray, mask: np.ndarray
                     ) -> np.ndarray:
    """Grid distances (n x P) of the samples ``mask`` selects, +inf elsewhere.

    X: n x 4 x 4 poses; points: n x P x 3 local samples (a broadcast view is fine); mask n x P.
    """
    out = np.full(mask.shape, np.inf)
    r, p = np.nonzero(mask)
    if len(r):
        local = points[r, p]
        world = np.einsum("nij,nj->ni", X[r, :3, :3], local) + X[r, :3, 3]
        out[r, p] = sdf.distance(world)
    return out


def sample_distances(hand: PlannerHand, sdf: ObjectSdf, link_poses: np.ndarray,
                     threshold: float) -> SampleDistances:
    """Coarse-to-fine distances of every link of B posed hands (see the module docstring):
    the samples of every cluster whose bound is within ``threshold`` are queried."""
    B, L = link_poses.shape[:2]
    minimum = np.empty((B, L))
    links = []
    for li, (clusters, centres) in enumerate(zip(hand.clusters, hand.cluster_centres(link_poses),
                                                      strict=True)):
        gap = sdf.distance(centres.reshape(-1, 3)).reshape(B, centres.shape[1]) - clusters.radius
        minimum[:, li] = gap.min(axis=1)
        rows = np.flatnonzero(minimum[:, li] <= threshold)
        near = gap[rows] <= threshold
        local = hand.link_points(li)
        d = masked_distances(sdf, link_poses[rows, li], np.broadcast_to(
            local, (len(rows),) + local.shape), near[:, clusters.member])
        if len(rows):
            minimum[rows, li] = np.minimum(d.min(axis=1),
                                           np.where(near, np.inf, gap[rows]).min(axis=1))
        links.append(LinkSamples(rows, d))
    return SampleDistances(minimum, minimum <= threshold, tuple(links))
