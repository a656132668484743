"""Batch evaluation of N grasps on one object: close-hand (optional), contacts, epsilon, hull
volume, interpenetration and force closure, with timings.

Each stage runs on chunks of ``EvaluationConfig.chunk`` grasps (epsilon on the process pool's
own chunks, ``planner.parallel``), a ``should_stop`` callable read between them: 550
Multi-FinGAN candidates on the completed mug or cracker box (2-2.8 s in all) read it at least
every 0.45 s. Every grasp's result is its own (the chunks change nothing, tested bit for
bit)."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields

import numpy as np

from planner.close_hand import CloseHandConfig, CloseHandResult, close_hand
from planner.contacts import (
    ContactDetectionConfig,
    GraspContacts,
    all_grasp_contacts,
    link_proximity,
)
from planner.errors import check_stop
from planner.hand import PlannerHand, check_grasps
from planner.interpenetration import InterpenetrationConfig, interpenetration_volumes
from planner.parallel import epsilon_many
from planner.quality import QualityConfig, QualityResult
from planner.sdf_grid import ObjectSdf

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EvaluationConfig:
    """close_hand: close the fingers before evaluating; workers: processes for epsilon;
    chunk: grasps per chunk of close-hand, contacts and interpenetration, between reads of
    ``evaluate_grasps``'s ``should_stop`` (the results do not depend on it)."""

    close_hand: bool = False
    workers: int = 2
    chunk: int = 64
    close: CloseHandConfig = CloseHandConfig()
    contact: ContactDetectionConfig = ContactDetectionConfig()
    quality: QualityConfig = QualityConfig()
    interpenetration: InterpenetrationConfig = InterpenetrationConfig()


@dataclass(frozen=True)
class ObjectInfo:
    """What the metric needs of the object: signed distance field, centre of mass [m] and the
    largest centre-to-vertex distance [m]."""

    sdf: ObjectSdf
    center_of_mass: np.ndarray
    max_radius: float

    @classmethod
    def from_sdf(cls, sdf: ObjectSdf) -> ObjectInfo:
        com = np.asarray(sdf.mesh.center_mass, dtype=float)
        radius = float(np.max(np.linalg.norm(sdf.mesh.vertices - com, axis=1)))
        return cls(sdf, com, radius)


@dataclass(frozen=True)
class GraspEvaluation:
    """Per grasp (N): joints after close-hand (or as given), contacts, epsilon [-], hull volume
    [-], interpenetration [cm^3], force closure, quality status; ``close`` when closed; timings
    [s] per stage for the whole batch."""

    q: np.ndarray
    contacts: list[GraspContacts]
    quality: list[QualityResult]
    interpenetration_cm3: np.ndarray
    close: CloseHandResult | None
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def epsilon(self) -> np.ndarray:
        return np.array([r.epsilon for r in self.quality])

    @property
    def volume(self) -> np.ndarray:
        return np.array([r.volume for r in self.quality])

    @property
    def force_closure(self) -> np.ndarray:
        return np.array([r.force_closure for r in self.quality])


def evaluate_grasps(hand: PlannerHand, obj: ObjectInfo, X_OH: np.ndarray, q: np.ndarray,
                    config: EvaluationConfig = EvaluationConfig(),
                    obstacle_plane: np.ndarray | None = None,
                    should_stop: Callable[[], bool] | None = None) -> GraspEvaluation:
    """Evaluate N grasps (module docstring); ``obstacle_plane`` (e.g. the table, in O) stops
    the closing fingers too (``close_hand``); contacts and scores are the object's alone.
    ``should_stop`` (None: never) is read between chunks: when it returns True the evaluation
    ends with :class:`planner.errors.PlannerStopped`."""
    X_OH, q = check_grasps(X_OH, q)
    chunks = [slice(i, i + max(1, config.chunk)) for i in range(0, len(q), max(1, config.chunk))]

    def each(what: str, function) -> list:
        parts = []
        for chunk in chunks:
            check_stop(should_stop, f"evaluation ({what})")
            parts.append(function(chunk))
        return parts

    timings: dict[str, float] = {}
    start = time.perf_counter()
    closed = None
    if config.close_hand:
        closed = _joined_close(each("close-hand", lambda c: close_hand(
            hand, obj.sdf, X_OH[c], q[c], config.close, obstacle_plane)), len(q))
        q = closed.q
    timings["close_hand"] = time.perf_counter() - start
    t = time.perf_counter()
    link_poses = hand.link_poses(X_OH, q)
    proximity = each("contacts", lambda c: link_proximity(hand, obj.sdf, link_poses[c],
                                                          config.contact))
    contacts = [c for prox in proximity for c in all_grasp_contacts(prox)]
    distance = np.concatenate([prox.distance for prox in proximity]) if proximity \
        else np.zeros((0, link_poses.shape[1]))
    timings["contacts"] = time.perf_counter() - t
    t = time.perf_counter()
    check_stop(should_stop, "evaluation (epsilon)")
    quality = epsilon_many([(c.points, -c.normals, c.tangent_ref) for c in contacts],
                           obj.center_of_mass, obj.max_radius, config.quality, config.workers,
                           should_stop=should_stop)
    timings["epsilon"] = time.perf_counter() - t
    t = time.perf_counter()
    clear = distance > 0
    volumes = np.concatenate([np.zeros(0)] + each("interpenetration", lambda c: (
        interpenetration_volumes(obj.sdf, hand.primitives(link_poses[c]),
                                 len(link_poses[c]), config.interpenetration,
                                 clear[c][:, hand.prim_link].ravel()))))
    timings["interpenetration"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - start
    _log.info("evaluated %d grasps in %.3f s (%s)", len(q), timings["total"],
              ", ".join(f"{k} {v:.3f}" for k, v in timings.items() if k != "total"))
    return GraspEvaluation(q, contacts, quality, volumes * 1e6, closed, timings)


def _joined_close(parts: list[CloseHandResult], n: int) -> CloseHandResult:
    """One close-hand result of the chunks' results, in order (``n`` grasps)."""
    if not parts:
        return CloseHandResult(np.zeros((n, 7)), np.zeros((n, 3), dtype=int), np.zeros(n),
                               np.zeros(n, dtype=bool))
    return CloseHandResult(*(np.concatenate([getattr(p, f.name) for p in parts])
                             for f in fields(CloseHandResult)))
