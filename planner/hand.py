"""The hand as grasp analysis sees it: kinematics, collision primitives and surface points.

Everything comes from the hand's SDF through :mod:`models.kinematics` (one source of truth):
link poses from ``BarrettKinematics``, collision primitives and their surface samples from the
parsed model. Poses are numpy float64 in the object frame O.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.kinematics import (
    BarrettKinematics,
    HandKinematicsConfig,
    sample_collision,
)
from planner.errors import GraspInputError
from planner.interpenetration import Primitives

_KIND = {"box": 0, "cylinder": 1}


@dataclass(frozen=True)
class HandQueryConfig:
    """point_spacing: surface sample spacing [m] for contact and close-hand queries;
    cluster_radius: largest distance [m] from a surface sample to the centre of its cluster
    (the coarse level that bounds a link's distance before its samples are queried)."""

    point_spacing: float = 0.004
    cluster_radius: float = 0.015


@dataclass(frozen=True)
class LinkClusters:
    """A coarse level over one link's surface samples: cluster centres (K x 3, link frame; each
    a sample), every sample's cluster (P), each cluster's radius (K, the largest centre-to-member
    distance). For any point p on the link, d(p) >= d(centre) - radius of its cluster, so K
    distance queries bound all P of them."""

    centres: np.ndarray
    member: np.ndarray
    radius: np.ndarray

    def bound(self, d_centres: np.ndarray) -> np.ndarray:
        """Lower bound (... ) of the link's sample distances from centre distances (... x K)."""
        return np.min(d_centres - self.radius, axis=-1)

    def cluster_max(self, per_sample: np.ndarray) -> np.ndarray:
        """Per cluster (K) the largest of a per-sample quantity (P), e.g. a lever arm."""
        out = np.full(len(self.centres), -np.inf)
        np.maximum.at(out, self.member, per_sample)
        return out


def cluster_samples(points: np.ndarray, radius: float) -> LinkClusters:
    """Greedy farthest-point clusters of ``points`` (P x 3) with every point within ``radius``
    of its cluster's centre (deterministic: starts at the first point)."""
    points = np.asarray(points, dtype=float)
    centres = [0]
    d = np.linalg.norm(points - points[0], axis=1)
    while d.max() > radius:
        i = int(np.argmax(d))
        centres.append(i)
        d = np.minimum(d, np.linalg.norm(points - points[i], axis=1))
    c = points[centres]
    dist = np.linalg.norm(points[:, None, :] - c[None], axis=2)
    member = np.argmin(dist, axis=1)
    radius_k = np.zeros(len(c))
    np.maximum.at(radius_k, member, dist[np.arange(len(points)), member])
    return LinkClusters(c, member, radius_k)


@dataclass(frozen=True)
class FingerChain:
    """One finger's closing joints, read from the SDF: X_PJ, unit axis (in J) and X_JC of the
    proximal (knuckle -> proximal) and distal (proximal -> distal) joints, link indices."""

    knuckle: int
    proximal: int
    distal: int
    X_PJ: tuple[np.ndarray, np.ndarray]
    axis: tuple[np.ndarray, np.ndarray]
    X_JC: tuple[np.ndarray, np.ndarray]


class PlannerHand:
    """Batched hand geometry for B grasps (X_OH: B x 4 x 4, q: B x 7 in the grasp order
    ``[spread, prox1..3, dist1..3]``)."""

    def __init__(self, sdf_path: str | Path | None = None,
                 config: HandQueryConfig = HandQueryConfig()) -> None:
        self.config = config
        self.kinematics = BarrettKinematics.from_sdf(
            sdf_path, HandKinematicsConfig(point_spacing=config.point_spacing))
        self.spec = self.kinematics.spec
        self.link_names = self.kinematics.link_names
        self.q_lower = self.kinematics.q_lower.numpy().copy()
        self.q_upper = self.kinematics.q_upper.numpy().copy()
        self.distal_coupling = np.array(self.kinematics.distal_multiplier)
        kin = self.kinematics
        self._tables = {
            "coupling": kin.coupling.numpy().copy(),
            "coupling_offset": kin.coupling_offset.numpy().copy(),
            "K": kin.joint_K.numpy().copy(), "K2": kin.joint_K2.numpy().copy(),
            "X_PJ": kin.joint_X_PJ.numpy().copy(), "X_JC": kin.joint_X_JC.numpy().copy(),
            "X_HB": kin.X_HB.numpy().copy(), "root": kin._root,
            "parent": list(kin._parent), "child": list(kin._child)}
        self._primitive_table()
        self._surface_table()
        self.clusters = tuple(cluster_samples(self.point_local[cols], config.cluster_radius)
                              for cols in self._link_columns)
        self.fingers = tuple(self._chain(k) for k in (1, 2, 3))

    def link_points(self, link: int) -> np.ndarray:
        """The surface samples (P x 3, link frame) of one link, the ones ``surface_points`` and
        ``clusters[link]`` use."""
        return self.point_local[self._link_columns[link]]

    def link_columns(self, link: int) -> np.ndarray:
        """Columns of ``surface_points`` that belong to one link."""
        return self._link_columns[link]

    def cluster_centres(self, link_poses: np.ndarray) -> list[np.ndarray]:
        """Per link, B x K x 3 cluster centres in O."""
        return [c.centres @ link_poses[:, li, :3, :3].transpose(0, 2, 1)
                + link_poses[:, li, None, :3, 3] for li, c in enumerate(self.clusters)]

    def link_poses(self, X_OH: np.ndarray, q: np.ndarray) -> np.ndarray:
        """B x L x 4 x 4 link poses in O, order ``link_names`` (no surface samples).

        The kinematics layer's tree composed in numpy from its own tables (per-call overhead a
        fraction of torch's on the small batches of annealing); equal to
        ``kinematics.link_poses`` to rounding (tested)."""
        X_OH, q = check_grasps(X_OH, q)
        if self.kinematics.config.clamp_joints:
            q = np.clip(q, self.q_lower, self.q_upper)
        k = self._tables
        values = q @ k["coupling"].T + k["coupling_offset"]  # B x J
        s, c = np.sin(values)[..., None, None], np.cos(values)[..., None, None]
        R_q = np.eye(3) + s * k["K"] + (1.0 - c) * k["K2"]
        X = np.zeros(values.shape + (4, 4))
        X[..., :3, :3] = R_q
        X[..., 3, 3] = 1.0
        X_PC = k["X_PJ"] @ X @ k["X_JC"]  # B x J x 4 x 4
        out = np.empty((len(q), len(self.link_names), 4, 4))
        out[:, k["root"]] = X_OH @ k["X_HB"]
        for j, (parent, child) in enumerate(zip(k["parent"], k["child"], strict=True)):
            out[:, child] = out[:, parent] @ X_PC[:, j]
        return out

    def primitives(self, link_poses: np.ndarray) -> Primitives:
        """The collision primitives of B posed hands, ``owner`` = grasp index."""
        B = len(link_poses)
        X = link_poses[:, self.prim_link] @ self.prim_X_LG[None]
        return Primitives(np.tile(self.prim_kind, B), np.tile(self.prim_size, (B, 1)),
                          X.reshape(-1, 4, 4), np.repeat(np.arange(B), len(self.prim_kind)))

    def surface_points(self, link_poses: np.ndarray) -> np.ndarray:
        """B x P x 3 surface samples in O (link of each: ``point_link``)."""
        out = np.empty((len(link_poses), len(self.point_local), 3))
        for li, cols in enumerate(self._link_columns):
            X = link_poses[:, li]
            out[:, cols] = self.point_local[cols] @ X[:, :3, :3].transpose(0, 2, 1) + X[:, None,
                                                                                      :3, 3]
        return out

    def link_samples(self, link: int, spacing: float) -> np.ndarray:
        """Surface samples (N x 3, link frame) of one link's collision geometry at ``spacing``."""
        return np.vstack([sample_collision(c, spacing).points
                          for c in self.spec.collisions.get(self.link_names[link], ())])

    def _primitive_table(self) -> None:
        kinds, sizes, links, poses = [], [], [], []
        for li, link in enumerate(self.link_names):
            for c in self.spec.collisions.get(link, ()):
                if c.shape not in _KIND:
                    raise GraspInputError(f"Collision shape {c.shape!r} of {link} is not "
                                          f"supported by grasp analysis; use {sorted(_KIND)}.")
                half = (np.array(c.params) / 2 if c.shape == "box"
                        else np.array([c.params[0], c.params[0], c.params[1] / 2]))
                kinds.append(_KIND[c.shape])
                sizes.append(half)
                links.append(li)
                poses.append(c.X_LG)
        self.prim_kind, self.prim_size = np.array(kinds), np.array(sizes)
        self.prim_link, self.prim_X_LG = np.array(links), np.array(poses)

    def _surface_table(self) -> None:
        """The kinematics layer's surface samples (link frames), so both use the same ones."""
        self.point_local = self.kinematics.points_link.numpy().copy()
        self.point_link = self.kinematics.point_link_index.numpy().copy()
        self._link_columns = [np.flatnonzero(self.point_link == li)
                              for li in range(len(self.link_names))]

    def _chain(self, k: int) -> FingerChain:
        prox, dist = self.spec.joint(f"bh_j{k}2_joint"), self.spec.joint(f"bh_j{k}3_joint")
        index = self.link_names.index
        return FingerChain(index(prox.parent), index(prox.child), index(dist.child),
                           (prox.X_PJ, dist.X_PJ), (prox.axis, dist.axis), (prox.X_JC, dist.X_JC))


def check_grasps(X_OH: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """B x 4 x 4 poses and B x 7 joints as float64; typed errors on bad shapes or NaN."""
    X_OH = np.asarray(X_OH, dtype=float)
    q = np.asarray(q, dtype=float)
    if X_OH.ndim == 2:
        X_OH, q = X_OH[None], q.reshape(1, -1)
    if X_OH.ndim != 3 or X_OH.shape[1:] != (4, 4) or q.shape != (len(X_OH), 7):
        raise GraspInputError(f"Expected X_OH B x 4 x 4 and q B x 7, got {X_OH.shape} and "
                              f"{q.shape}.")
    bad = ~(np.isfinite(X_OH).all(axis=(1, 2)) & np.isfinite(q).all(axis=1))
    if np.any(bad):
        raise GraspInputError(f"Grasp(s) {np.flatnonzero(bad)[:10].tolist()} contain NaN or "
                              "infinity in the pose or joints.")
    R = X_OH[:, :3, :3]
    err = np.abs(R @ R.transpose(0, 2, 1) - np.eye(3)).max(axis=(1, 2))
    if np.any(err > 1e-6):
        raise GraspInputError(f"Grasp(s) {np.flatnonzero(err > 1e-6)[:10].tolist()} have a "
                              "rotation that is not orthonormal.")
    return X_OH, q
