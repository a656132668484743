"""The source-independent evaluation and ranking of candidate grasps: close the hand on the
estimated mesh, score every candidate (epsilon, interpenetration), rank them with
``planner.ranking`` and leave out those that reach below the table.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from perception.plane import Plane
from planner.errors import check_stop
from planner.evaluate import EvaluationConfig, GraspEvaluation, ObjectInfo, evaluate_grasps
from planner.grasp_io import Grasp, GraspSet
from planner.hand import PlannerHand
from planner.ranking import RankingConfig, rank_grasps
from planner.sdf_grid import ObjectSdf
from trial.grasp_sources.base import CandidateSet

__all__ = ["RankedCandidates", "evaluate_candidates", "hand_heights", "object_info",
           "passed_over", "passed_over_text", "source_table_plane", "table_plane_in_object"]

LOGGER = logging.getLogger(__name__)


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


def table_plane_in_object(X_WO: np.ndarray, plane: Plane) -> np.ndarray:
    """``(nx, ny, nz, offset)`` of the table ``plane`` (world) in the object frame O."""
    n_W, offset_W = np.asarray(plane.normal, dtype=float), float(plane.offset)
    R, p = X_WO[:3, :3], X_WO[:3, 3]
    return np.concatenate([R.T @ n_W, [offset_W + n_W @ p]])


def source_table_plane(X_WO: np.ndarray, plane: Plane, clearance: float) -> np.ndarray:
    """``(nx, ny, nz, offset)`` in the object frame O (pose ``X_WO``, 4 x 4) of the table
    ``plane`` (world) raised by ``clearance`` [m], as a grasp source is given it
    (``n . p + offset >= 0`` is at least ``clearance`` above the table): one function for the
    trial's grasp stage and the benchmark's Table I (``grasp_data.sampling``)."""
    table_O = table_plane_in_object(np.asarray(X_WO, dtype=float), plane)
    table_O[3] -= clearance
    return table_O


def object_info(mesh_O, should_stop: Callable[[], bool] | None = None) -> ObjectInfo:
    """Signed-distance grid and mass data of the estimated mesh (frame O); ``should_stop`` is
    read while the grid is built (``ObjectSdf.from_mesh``: ``PlannerStopped``)."""
    return ObjectInfo.from_sdf(ObjectSdf.from_mesh(mesh_O, should_stop=should_stop))


def hand_heights(hand: PlannerHand, X_OH: np.ndarray, q: np.ndarray, X_WO: np.ndarray,
                 plane: Plane, backoff: float = 0.0) -> np.ndarray:
    """Lowest height [m] of each hand's surface samples above the table ``plane``
    (world); ``backoff`` [m] moves the hand back along -z_H first
    (the pre-grasp pose)."""
    X = np.asarray(X_OH, dtype=float).copy()
    X[:, :3, 3] -= backoff * X[:, :3, 2]
    points_O = hand.surface_points(hand.link_poses(X, q))
    points_W = points_O @ X_WO[:3, :3].T + X_WO[:3, 3]
    heights = plane.height(points_W.reshape(-1, 3)).reshape(points_W.shape[:2])
    return heights.min(axis=1)


def evaluate_candidates(hand: PlannerHand, obj: ObjectInfo, candidates: CandidateSet,
                        X_WO: np.ndarray, table_plane: Plane, backoff: float = 0.10,
                        ranking: RankingConfig = RankingConfig(),
                        config: EvaluationConfig = EvaluationConfig(close_hand=True),
                        should_stop: Callable[[], bool] | None = None) -> RankedCandidates:
    """Close the hand on each candidate, score and rank them (``planner.ranking``); candidates
    whose hand, at the source's posture, reaches below the table at the grasp or the pre-grasp
    pose are left out of the order (they cannot be reached). Close-hand stops the fingers on
    the table plane as on the object (the real fingers stop on it), so a grasp whose fingers
    would need to pass through the table is scored with the contacts it can make.
    ``should_stop`` is read between the evaluation's chunks (``evaluate_grasps``) and between
    the two table checks: when it returns True, ``PlannerStopped``."""
    evaluation = evaluate_grasps(hand, obj, candidates.X_OH, candidates.q_pregrasp, config,
                                 table_plane_in_object(np.asarray(X_WO, dtype=float),
                                                       table_plane), should_stop)
    order = rank_grasps(evaluation.interpenetration_cm3, evaluation.epsilon, ranking)
    heights = []
    for distance in (0.0, backoff):  # at the grasp pose, then at the pre-grasp pose
        check_stop(should_stop, "evaluation (table check)")
        heights.append(hand_heights(hand, candidates.X_OH, candidates.q_pregrasp, X_WO,
                                    table_plane, distance))
    low = np.minimum(*heights)
    above = low > ranking.min_table_height
    LOGGER.info("%d of %d candidates reach below the table plane", int((~above).sum()),
                len(above))
    return RankedCandidates(evaluation, order[above[order]], np.asarray(evaluation.q),
                            evaluation.epsilon, np.asarray(evaluation.interpenetration_cm3),
                            dict(evaluation.timings), low)


def passed_over(ranked: RankedCandidates, chosen_index: int, attempts: list[dict]) -> dict:
    """Why the candidates ranked above the executed one were not executed: its rank (0: the
    first), per failed phase the count of better-ranked candidates whose last planning attempt
    failed there (``plan_grasp_motion``'s attempts), those never tried, how many of them had
    force closure, and the force-closure candidates the table filter left out of the order."""
    order = [int(i) for i in ranked.order]
    rank = order.index(int(chosen_index))
    fc = ranked.evaluation.force_closure
    last: dict[int, str] = {}
    for attempt in attempts:
        last[int(attempt["index"])] = attempt["phase"]
    by_phase: dict[str, int] = {}
    for index in order[:rank]:
        phase = last.get(index, "not tried")
        by_phase[phase] = by_phase.get(phase, 0) + 1
    return {"rank": rank, "by_phase": by_phase,
            "force_closure_above": int(sum(bool(fc[i]) for i in order[:rank])),
            "force_closure_below_table": int(sum(bool(f) for i, f in enumerate(fc)
                                                 if i not in set(order)))}


def passed_over_text(summary: dict) -> str:
    """``passed_over`` in one phrase, e.g. "rank 8: ranks 1-7 (3 with force closure) failed
    planning at pregrasp 5, approach 2; 2 force-closure candidates reach below the table"."""
    parts = []
    rank = summary["rank"]
    if rank > 0:
        phases = ", ".join(f"{phase} {n}" for phase, n in sorted(
            summary["by_phase"].items(), key=lambda item: -item[1]))
        above = "rank 1" if rank == 1 else f"ranks 1-{rank}"
        parts.append(f"{above} ({summary['force_closure_above']} with force closure) failed "
                     f"planning at {phases}")
    if summary["force_closure_below_table"]:
        parts.append(f"{summary['force_closure_below_table']} force-closure candidates reach "
                     "below the table")
    return f"executed rank {rank + 1}" + (": " + "; ".join(parts) if parts else "")

