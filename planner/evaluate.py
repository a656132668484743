"""Batch evaluation of N grasps on one object: close-hand (optional), contacts, epsilon, hull
volume, interpenetration and force closure, with timings."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from planner.close_hand import CloseHandConfig, CloseHandResult, close_hand
from planner.contacts import (
    ContactDetectionConfig,
    GraspContacts,
    all_grasp_contacts,
    link_proximity,
)
from planner.hand import PlannerHand, check_grasps
from planner.interpenetration import InterpenetrationConfig, interpenetration_volumes
from planner.parallel import epsilon_many
from planner.quality import QualityConfig, QualityResult
from planner.sdf_grid import ObjectSdf

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EvaluationConfig:
    """close_hand: close the fingers before evaluating; workers: processes for epsilon."""

    close_hand: bool = False
    workers: int = 2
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
                    obstacle_plane: np.ndarray | None = None) -> GraspEvaluation:
    """Evaluate N grasps (module docstring); ``obstacle_plane`` (e.g. the table, in O) stops
    the closing fingers too (``close_hand``); contacts and scores are the object's alone."""
    X_OH, q = check_grasps(X_OH, q)
    timings: dict[str, float] = {}
    start = time.perf_counter()
    closed = None
    if config.close_hand:
        closed = close_hand(hand, obj.sdf, X_OH, q, config.close, obstacle_plane)
        q = closed.q
    timings["close_hand"] = time.perf_counter() - start
    t = time.perf_counter()
    link_poses = hand.link_poses(X_OH, q)
    prox = link_proximity(hand, obj.sdf, link_poses, config.contact)
    contacts = all_grasp_contacts(prox)
    timings["contacts"] = time.perf_counter() - t
    t = time.perf_counter()
    quality = epsilon_many([(c.points, -c.normals, c.tangent_ref) for c in contacts],
                           obj.center_of_mass, obj.max_radius, config.quality, config.workers)
    timings["epsilon"] = time.perf_counter() - t
    t = time.perf_counter()
    clear = (prox.distance > 0)[:, hand.prim_link].ravel()
    volumes = interpenetration_volumes(obj.sdf, hand.primitives(link_poses), len(q),
                                       config.interpenetration, clear)
    timings["interpenetration"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - start
    _log.info("evaluated %d grasps in %.3f s (%s)", len(q), timings["total"],
              ", ".join(f"{k} {v:.3f}" for k, v in timings.items() if k != "total"))
    return GraspEvaluation(q, contacts, quality, volumes * 1e6, closed, timings)
