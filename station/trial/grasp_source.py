"""Grasp sources behind one interface, and the source-independent evaluation and ranking.

A source turns the estimated object (mesh in its frame O) into candidate grasps: hand poses
X_OH and pre-grasp hand postures (the posture that leaves a small gap, closed on the object by
close-hand). ``evaluate_candidates`` then closes the hand on the estimated mesh, scores every
candidate (epsilon, interpenetration) and ranks them with ``planner.ranking``.

Sources: ``sa`` (the GraspIt!-style simulated-annealing baseline). ``multifingan`` is not built
yet (its issue comes later) and raises :class:`GraspSourceError` naming the valid sources.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np

from planner.annealing import AnnealingConfig, plan_grasps_sa
from planner.evaluate import EvaluationConfig, GraspEvaluation, ObjectInfo, evaluate_grasps
from planner.grasp_io import Grasp, GraspSet
from planner.hand import PlannerHand
from planner.ranking import RankingConfig, rank_grasps
from planner.sdf_grid import ObjectSdf
from station.errors import StationError

__all__ = ["GRASP_SOURCES", "CandidateSet", "GraspSourceError", "RankedCandidates",
           "SaGraspSource", "evaluate_candidates", "hand_heights", "make_grasp_source",
           "object_info", "table_plane_in_object"]

LOGGER = logging.getLogger(__name__)
GRASP_SOURCES = ("sa",)


class GraspSourceError(StationError, ValueError):
    """Unknown or unavailable grasp source."""


@dataclass
class CandidateSet:
    success: bool
    status: str
    X_OH: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    q_pregrasp: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    timings: dict[str, float] = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)


@dataclass
class RankedCandidates:
    evaluation: GraspEvaluation
    order: np.ndarray
    """Candidate indices in trial order."""
    q_grasp: np.ndarray
    """(N, 7) [rad] after close-hand."""
    epsilon: np.ndarray
    interpenetration_cm3: np.ndarray
    timings: dict[str, float]
    table_height: np.ndarray
    """(N,) [m] lowest hand point above the table at the grasp and pre-grasp poses."""

    def grasp_set(self, candidates: CandidateSet, source: str, object_name: str) -> GraspSet:
        """All candidates with their scores and rank, in the project's grasp format."""
        rank = np.full(len(candidates.X_OH), -1)
        rank[self.order] = np.arange(len(self.order))
        grasps = [Grasp(candidates.X_OH[i], self.q_grasp[i], None,
                        {"epsilon": float(self.epsilon[i]),
                         "interpenetration_cm3": float(self.interpenetration_cm3[i]),
                         "force_closure": bool(self.evaluation.force_closure[i]),
                         "table_height": float(self.table_height[i])},
                        extra={"q_pregrasp": candidates.q_pregrasp[i].tolist(),
                               "rank": int(rank[i]) if rank[i] >= 0 else None})
                  for i in range(len(candidates.X_OH))]
        return GraspSet(grasps, {"name": object_name, "frame": "estimated object O"}, source,
                        candidates.metadata)


class SaGraspSource:
    """The simulated-annealing baseline on the estimated mesh (``planner.plan_grasps_sa``)."""

    name = "sa"

    def __init__(self, config: AnnealingConfig = AnnealingConfig(),
                 hand: PlannerHand | None = None):
        self.config = replace(config, evaluate=False)
        self.hand = hand or PlannerHand()

    def generate(self, obj: ObjectInfo, table_plane_O=None) -> CandidateSet:
        """Candidates on ``obj``; ``table_plane_O``: ``(nx, ny, nz, offset)`` of the table in O
        (an obstacle for the annealer's legality test), or None."""
        start = time.perf_counter()
        total = self.config.steps - self.config.k0

        def progress(step: int, best: float) -> None:
            LOGGER.info("sa: %d/%d iterations, best energy %.4g, %.0f s", step - self.config.k0,
                        total, best, time.perf_counter() - start)

        plane = None if table_plane_O is None else tuple(float(v) for v in table_plane_O)
        config = replace(self.config, progress_every=max(1, total // 5), table_plane=plane)
        result = plan_grasps_sa(self.hand, obj, config, progress)
        timings = {"anneal": time.perf_counter() - start}
        meta = {"steps": self.config.steps, "k0": self.config.k0, "chains": self.config.chains,
                "seed": self.config.seed, "status": result.status}
        if not result.success or len(result.X_OH) == 0:
            return CandidateSet(False, f"sa: {result.status}", timings=timings, metadata=meta)
        return CandidateSet(True, "ok", np.asarray(result.X_OH), np.asarray(result.q_pregrasp),
                            timings, meta)


def make_grasp_source(name: str, seed: int = 0, sa_steps: int | None = None,
                      hand: PlannerHand | None = None):
    """The grasp source called ``name`` (GRASP_SOURCES), seeded."""
    if name == "sa":
        config = AnnealingConfig(seed=seed)
        if sa_steps is not None:
            config = replace(config, steps=config.k0 + int(sa_steps))
        return SaGraspSource(config, hand)
    if name == "multifingan":
        raise GraspSourceError("grasp source 'multifingan' is not built yet (Multi-FinGAN comes "
                               f"with its own issue); valid: {', '.join(GRASP_SOURCES)}")
    raise GraspSourceError(f"unknown grasp source {name!r}; valid: {', '.join(GRASP_SOURCES)}")


def table_plane_in_object(X_WO: np.ndarray, plane) -> np.ndarray:
    """``(nx, ny, nz, offset)`` of the table ``plane`` (``station.perception.Plane``, world)
    in the object frame O."""
    n_W, offset_W = np.asarray(plane.normal, dtype=float), float(plane.offset)
    R, p = X_WO[:3, :3], X_WO[:3, 3]
    return np.concatenate([R.T @ n_W, [offset_W + n_W @ p]])


def object_info(mesh_O) -> ObjectInfo:
    """Signed-distance grid and mass data of the estimated mesh (frame O)."""
    return ObjectInfo.from_sdf(ObjectSdf.from_mesh(mesh_O))


def hand_heights(hand: PlannerHand, X_OH: np.ndarray, q: np.ndarray, X_WO: np.ndarray,
                 plane, backoff: float = 0.0) -> np.ndarray:
    """Lowest height [m] of each hand's surface samples above the table ``plane``
    (``station.perception.Plane``, world); ``backoff`` [m] moves the hand back along -z_H first
    (the pre-grasp pose)."""
    X = np.asarray(X_OH, dtype=float).copy()
    X[:, :3, 3] -= backoff * X[:, :3, 2]
    points_O = hand.surface_points(hand.link_poses(X, q))
    points_W = points_O @ X_WO[:3, :3].T + X_WO[:3, 3]
    heights = plane.height(points_W.reshape(-1, 3)).reshape(points_W.shape[:2])
    return heights.min(axis=1)


def evaluate_candidates(hand: PlannerHand, obj: ObjectInfo, candidates: CandidateSet,
                        X_WO: np.ndarray, table_plane, backoff: float = 0.10,
                        ranking: RankingConfig = RankingConfig(),
                        config: EvaluationConfig = EvaluationConfig(close_hand=True)
                        ) -> RankedCandidates:
    """Close the hand on each candidate, score and rank them (``planner.ranking``); candidates
    whose hand, at the source's posture, reaches below the table at the grasp or the pre-grasp
    pose are left out of the order (they cannot be reached; the closed posture is not checked:
    close-hand does not know the table, the real fingers stop on it)."""
    evaluation = evaluate_grasps(hand, obj, candidates.X_OH, candidates.q_pregrasp, config)
    order = rank_grasps(evaluation.interpenetration_cm3, evaluation.epsilon, ranking)
    low = np.minimum(
        hand_heights(hand, candidates.X_OH, candidates.q_pregrasp, X_WO, table_plane),
        hand_heights(hand, candidates.X_OH, candidates.q_pregrasp, X_WO, table_plane, backoff))
    above = low > ranking.table_clearance
    LOGGER.info("%d of %d candidates reach below the table plane", int((~above).sum()),
                len(above))
    return RankedCandidates(evaluation, order[above[order]], np.asarray(evaluation.q),
                            evaluation.epsilon, np.asarray(evaluation.interpenetration_cm3),
                            dict(evaluation.timings), low)
