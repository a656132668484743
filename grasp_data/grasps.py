"""Good Barrett grasps of one object, labelled with their taxonomy class.

Candidates come from two sources (``GraspSearchConfig``): the surface-approach sampler with the
spread of a random class's average posture (so every class's hand shape is tried), with the palm
on the surface, backed off to first contact with pre-flexed fingers, or further away, and the
simulated-annealing baseline. Every candidate is closed and evaluated by
``planner.evaluate_grasps`` (close-hand, contacts, 6-D epsilon at mu, interpenetration); a grasp
is kept when it is force closure, interpenetrates at most the limit, stays above the table of
the object's upright resting pose (the table stops the closing fingers as the object does) with
the postures the hand really has (``grasp_data.table_checks``: sampler candidates start
pre-flexed where open fingers would reach into the table; the robot's arrival posture, the
closed one opened by the pre-grasp gap, clears it at the grasp and where the approach starts),
and is far enough from the grasps kept before it. Grasps of objects symmetric about the
vertical axis are also tried at their symmetric turns (``grasp_data.symmetry``, the paper's
augmentation). Its class comes from ``planner.taxonomy.label_grasps`` on the closed posture
and its palm contact.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np

from cell.barrett import HAND_BASE_LINK
from cell.taxonomy import CLASS_AVERAGE_RAD, GRASP_CLASSES
from grasp_data.config import GraspSearchConfig
from grasp_data.symmetry import rotated_about_vertical, vertical_symmetry
from grasp_data.table_checks import (
    arrival_clear,
    preflex_to_clear,
    table_gap,
    upright_table_plane,
)
from planner.annealing import AnnealingConfig, plan_grasps_sa
from planner.close_hand import STOP_REASONS
from planner.contacts import GraspContacts
from planner.evaluate import EvaluationConfig, ObjectInfo, evaluate_grasps
from planner.grasp_io import Grasp, GraspSet
from planner.hand import PlannerHand
from planner.proximity import sample_distances
from planner.quality import QualityConfig
from planner.sampling import ApproachSamplerConfig, surface_approach_grasps
from planner.taxonomy import label_grasps

_log = logging.getLogger(__name__)
SOURCES = ("sampler", "sa", "symmetry")
EPSILON_DECIMALS = 9
"""Kept grasps are ordered by epsilon rounded to this many decimals, ties in the order found."""


@dataclass
class ObjectGrasps:
    """The kept grasps of one object (K), best epsilon first: X_OH (K x 4 x 4, O), q (K x 7,
    closed), q_pregrasp (K x 7, before closing), epsilon [-], interpenetration [cm^3], class
    index, palm contact, source (index into SOURCES), contacts; per source the candidates
    evaluated and kept; timings [s]."""

    X_OH: np.ndarray
    q: np.ndarray
    q_pregrasp: np.ndarray
    epsilon: np.ndarray
    interpenetration_cm3: np.ndarray
    grasp_class: np.ndarray
    palm_contact: np.ndarray
    source: np.ndarray
    contacts: list[GraspContacts]
    candidates: dict[str, int] = field(default_factory=dict)
    kept_by_source: dict[str, int] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.epsilon)

    def grasp_set(self, object_name: str, link_names: tuple[str, ...], mu: float) -> GraspSet:
        """The grasps in the project's grasp-file form (``planner.grasp_io``)."""
        out = []
        for i in range(len(self)):
            c = self.contacts[i]
            records = [{"point": c.points[k].tolist(), "normal": c.normals[k].tolist(),
                        "link": link_names[c.link[k]], "distance": float(c.distance[k])}
                       for k in range(len(c.link))]
            scores = {"epsilon": float(self.epsilon[i]), "force_closure": True,
                      "interpenetration_cm3": float(self.interpenetration_cm3[i]),
                      "n_contacts": len(c.link), "mu": mu}
            extra = {"q_before_close": self.q_pregrasp[i].tolist(),
                     "source": SOURCES[self.source[i]],
                     "palm_contact": bool(self.palm_contact[i]),
                     "class_name": GRASP_CLASSES[self.grasp_class[i]]}
            out.append(Grasp(self.X_OH[i].copy(), self.q[i].copy(), int(self.grasp_class[i]),
                             scores, records, extra))
        return GraspSet(out, {"name": object_name}, "grasp_data",
                        {"candidates": self.candidates, "kept_by_source": self.kept_by_source,
                         "evaluation": {"close_hand": True, "mu": mu}})


def class_preshapes(n: int, rng: np.random.Generator, jitter: float) -> np.ndarray:
    """n open postures (n x 7) whose spread is a random class's average spread +- jitter."""
    averages = np.array(CLASS_AVERAGE_RAD)
    q = np.zeros((n, 7))
    q[:, 0] = averages[rng.integers(len(averages), size=n), 0] + rng.uniform(-jitter, jitter, n)
    return np.clip(q, 0.0, None)


def _rotation_angles(R: np.ndarray, kept: np.ndarray) -> np.ndarray:
    cos = (np.einsum("kij,ij->k", kept, R) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def distinct(X_OH: np.ndarray, order: np.ndarray, config: GraspSearchConfig,
             kept: list[int] | None = None, pool: np.ndarray | None = None,
             labels: np.ndarray | None = None, held: np.ndarray | None = None,
             cap: int | None = None) -> list[int]:
    """Greedy selection in ``order``: a grasp is kept when every grasp kept before it (``kept``
    indices into ``pool``, default X_OH itself) is at least ``min_translation`` away or rotated
    by at least ``min_rotation_deg``, and, with ``labels`` (class per grasp), while its class
    holds fewer than ``cap`` (``held``: the counts per class before, updated in place); a
    grasp passed over for its class keeps no other out. Returns the indices into X_OH kept."""
    chosen: list[int] = []
    ref_R = [] if pool is None or not kept else [pool[k, :3, :3] for k in kept]
    ref_t = [] if pool is None or not kept else [pool[k, :3, 3] for k in kept]
    for i in order:
        if labels is not None and held[labels[i]] >= cap:
            continue
        if ref_R:
            far = np.linalg.norm(np.asarray(ref_t) - X_OH[i, :3, 3], axis=1) \
                >= config.min_translation
            turned = _rotation_angles(X_OH[i, :3, :3], np.asarray(ref_R)) \
                >= config.min_rotation_deg
            if not np.all(far | turned):
                continue
        chosen.append(int(i))
        if labels is not None:
            held[labels[i]] += 1
        ref_R.append(X_OH[i, :3, :3])
        ref_t.append(X_OH[i, :3, 3])
    return chosen


class _Collector:
    """Accumulates the kept grasps over batches and sources."""

    def __init__(self, hand: PlannerHand, obj: ObjectInfo, plane: np.ndarray,
                 config: GraspSearchConfig) -> None:
        self.hand, self.obj, self.plane, self.config = hand, obj, plane, config
        # Epsilon on this process only: the pipeline already runs one object per core, and a
        # worker that forked processes of its own could deadlock (threads of torch and Drake).
        self.evaluation = EvaluationConfig(close_hand=True, workers=1,
                                           quality=replace(QualityConfig(), mu=config.mu))
        self.palm = hand.link_names.index(HAND_BASE_LINK)
        self.rows: list[dict] = []
        self.candidates = dict.fromkeys(SOURCES, 0)
        self.cap_base = config.target
        """The count the class cap is a share of (``GraspSearchConfig.max_class_share``)."""

    def class_cap(self) -> int:
        """Most grasps of one class kept (the cap's share of ``cap_base``, at least 1)."""
        return max(1, int(np.ceil(self.config.max_class_share * self.cap_base)))

    def add(self, X_OH: np.ndarray, q_pre: np.ndarray, source: str) -> int:
        """Evaluate candidates and keep the good, distinct ones; returns how many were kept."""
        if len(X_OH) == 0:
            return 0
        self.candidates[source] += len(X_OH)
        # The fingers stop table_clearance above the table: the plane raised by it.
        raised = self.plane - np.array([0.0, 0.0, 0.0, self.config.table_clearance])
        ev = evaluate_grasps(self.hand, self.obj, X_OH, q_pre, self.evaluation, raised)
        eps = ev.epsilon
        surface = self.hand.surface_points(self.hand.link_poses(X_OH, ev.q))
        height = (surface @ self.plane[:3] + self.plane[3]).min(axis=1)
        good = (ev.force_closure & (eps >= self.config.min_epsilon)
                & (ev.interpenetration_cm3 <= self.config.max_interpenetration_cm3)
                & (height >= 0.5 * self.config.table_clearance) & ev.close.success)
        good &= arrival_clear(self.hand, self.plane, X_OH, ev.q, self.config)
        idx = np.flatnonzero(good)
        # Ties (a grasp and its symmetric copy) stay in candidate order: epsilon is rounded
        # below the last bits that differ between processes (thread counts change the sums).
        order = idx[np.argsort(-np.round(eps[idx], EPSILON_DECIMALS), kind="stable")]
        palm = np.array([np.any(c.link == self.palm) for c in ev.contacts])
        labels = label_grasps(ev.q, palm)
        pool = (np.stack([r["X_OH"] for r in self.rows]) if self.rows else None)
        held = np.bincount([r["class"] for r in self.rows], minlength=len(GRASP_CLASSES))
        chosen = distinct(X_OH, order, self.config, list(range(len(self.rows))), pool,
                          labels, held, self.class_cap())
        for i in chosen:
            self.rows.append({"X_OH": X_OH[i], "q": ev.q[i], "q_pre": q_pre[i],
                              "epsilon": eps[i], "interp": ev.interpenetration_cm3[i],
                              "class": labels[i], "palm": palm[i],
                              "source": SOURCES.index(source), "contacts": ev.contacts[i],
                              "stop": [STOP_REASONS[r] for r in ev.close.stop_reason[i]]})
        return len(chosen)

    def result(self, timings: dict[str, float]) -> ObjectGrasps:
        rows = sorted(self.rows, key=lambda r: -round(float(r["epsilon"]), EPSILON_DECIMALS))

        def stack(key, shape):
            return np.stack([r[key] for r in rows]) if rows else np.zeros(shape)

        kept = {s: sum(r["source"] == i for r in rows) for i, s in enumerate(SOURCES)}
        return ObjectGrasps(stack("X_OH", (0, 4, 4)), stack("q", (0, 7)), stack("q_pre", (0, 7)),
                            np.array([r["epsilon"] for r in rows]),
                            np.array([r["interp"] for r in rows]),
                            np.array([r["class"] for r in rows], dtype=int),
                            np.array([r["palm"] for r in rows], dtype=bool),
                            np.array([r["source"] for r in rows], dtype=int),
                            [r["contacts"] for r in rows], dict(self.candidates), kept, timings)


def approach_to_contact(hand: PlannerHand, sdf, plane: np.ndarray, X_OH: np.ndarray,
                        q: np.ndarray, config: GraspSearchConfig) -> tuple[np.ndarray, np.ndarray]:
    """Back each hand off along its approach axis (-z of H) in ``approach_step`` steps to the
    first pose where it is ``approach_gap`` clear of the object and ``table_clearance`` clear
    of the table; hands with no such pose within ``approach_max`` are dropped. Returns the
    moved poses and their postures."""
    offsets = np.arange(0.0, config.approach_max + 1e-9, config.approach_step)
    chosen = np.full(len(X_OH), np.nan)
    todo = np.arange(len(X_OH))
    for offset in offsets:
        if len(todo) == 0:
            break
        X = X_OH[todo].copy()
        X[:, :3, 3] -= offset * X[:, :3, 2]
        poses = hand.link_poses(X, q[todo])
        clear = ((sample_distances(hand, sdf, poses, config.approach_gap).minimum.min(axis=1)
                  >= config.approach_gap)
                 & (table_gap(hand, poses, plane) >= config.table_clearance))
        chosen[todo[clear]] = offset
        todo = todo[~clear]
    found = np.isfinite(chosen)
    X = X_OH[found].copy()
    X[:, :3, 3] -= chosen[found, None] * X[:, :3, 2]
    return X, q[found]


def fingers_clear_of_object(hand: PlannerHand, sdf, X_OH: np.ndarray, q: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
    """The palm candidates whose finger links all start outside the object (the palm itself
    may touch it). The open fingers lie in the palm's plane and the spread knuckles stand 1 cm
    out of it, so a palm on a flat face starts with them inside the object: such candidates
    were closed and then refused for interpenetration (measured), and pre-flexing freed none
    (the knuckles do not flex). Returns the kept poses and postures."""
    if len(X_OH) == 0:
        return X_OH, q
    minimum = sample_distances(hand, sdf, hand.link_poses(X_OH, q), 0.0).minimum
    keep = np.delete(minimum, hand.link_names.index(HAND_BASE_LINK), axis=1).min(axis=1) >= 0.0
    return X_OH[keep], q[keep]


def _sampler_round(hand: PlannerHand, mesh, sdf, config: GraspSearchConfig,
                   rng: np.random.Generator, plane: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One round of ``config.batch`` candidates of the three kinds (GraspSearchConfig)."""
    n_palm = int(round(config.palm_fraction * config.batch))
    n_contact = int(round(config.contact_fraction * config.batch))
    n_far = config.batch - n_palm - n_contact
    X_parts, q_parts = [], []
    for n, standoff, palm in ((n_palm, config.palm_standoff, True),
                              (n_far, config.standoff, False)):
        if n > 0:
            X = surface_approach_grasps(mesh, n, rng, ApproachSamplerConfig(standoff=standoff))[0]
            q = class_preshapes(n, rng, config.spread_jitter)
            if palm:
                X, q = fingers_clear_of_object(hand, sdf, X, q)
            X_parts.append(X)
            q_parts.append(q)
    if n_contact > 0:
        X = surface_approach_grasps(mesh, n_contact, rng,
                                    ApproachSamplerConfig(standoff=(0.0, 0.0)))[0]
        q = class_preshapes(n_contact, rng, config.spread_jitter)
        q[:, 1:4] = rng.uniform(0.0, config.preflex_max, (n_contact, 1))
        X, q = approach_to_contact(hand, sdf, plane, X, q, config)
        X[:, :3, 3] -= rng.uniform(0.0, config.approach_extra, (len(X), 1)) * X[:, :3, 2]
        X_parts.append(X)
        q_parts.append(q)
    return np.concatenate(X_parts), np.concatenate(q_parts)


def _clear_candidates(hand: PlannerHand, mesh, sdf, plane: np.ndarray,
                      config: GraspSearchConfig, rng: np.random.Generator
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``config.batch`` sampler candidates whose starting hand is clear of the table,
    pre-flexed where their open fingers would reach into it (``preflex_to_clear``; drawn in
    rounds of a batch, at most 8): approaches from below the table cannot be grasps."""
    X_all, q_all = [], []
    for _ in range(8):
        X, q = _sampler_round(hand, mesh, sdf, config, rng, plane)
        X, q = preflex_to_clear(hand, plane, X, q, config)
        X_all.append(X)
        q_all.append(q)
        if sum(len(x) for x in X_all) >= config.batch:
            break
    return (np.concatenate(X_all)[:config.batch], np.concatenate(q_all)[:config.batch])


def find_object_grasps(hand: PlannerHand, obj: ObjectInfo, mesh, config: GraspSearchConfig,
                       rng: np.random.Generator) -> ObjectGrasps:
    """The kept grasps of one object (module docstring); ``mesh`` in O (the sampler's surface
    and the resting table plane)."""
    plane = upright_table_plane(mesh.vertices)
    collector = _Collector(hand, obj, plane, config)
    timings = {"sa": 0.0, "sampler": 0.0, "symmetry": 0.0}
    start = time.perf_counter()
    for run in range(config.sa_runs):
        sa = AnnealingConfig(seed=int(rng.integers(2**31)), evaluate=False,
                             table_plane=tuple(plane[:3]) + (float(plane[3])
                                                             - config.table_clearance,))
        sa = sa.with_friction(config.mu)
        if config.sa_iterations is not None:
            sa = replace(sa, steps=sa.k0 + config.sa_iterations)
        result = plan_grasps_sa(hand, obj, sa)
        kept = collector.add(result.X_OH, result.q_pregrasp, "sa")
        _log.info("sa run %d: %d candidates, %d kept", run + 1, len(result.X_OH), kept)
    timings["sa"] = time.perf_counter() - start
    t = time.perf_counter()
    stale = 0
    for batch in range(config.max_batches):
        if len(collector.rows) >= config.target:
            break
        X, q = _clear_candidates(hand, mesh, obj.sdf, plane, config, rng)
        stale = stale + 1 if collector.add(X, q, "sampler") < config.stale_kept else 0
        if config.stale_batches and stale >= config.stale_batches:
            _log.info("sampler: %d batches in a row kept fewer than %d grasps; stopped after "
                      "%d of %d", stale, config.stale_kept, batch + 1, config.max_batches)
            break
    timings["sampler"] = time.perf_counter() - t
    t = time.perf_counter()
    centre, angles = vertical_symmetry(obj.sdf, mesh, config, rng)
    if len(angles) and collector.rows:
        X_kept = np.stack([r["X_OH"] for r in collector.rows])
        q_kept = np.stack([r["q_pre"] for r in collector.rows])
        X_sym = np.concatenate([rotated_about_vertical(X_kept, centre, a) for a in angles])
        collector.cap_base = config.target * (1 + len(angles))
        kept = collector.add(X_sym, np.tile(q_kept, (len(angles), 1)), "symmetry")
        _log.info("symmetry: %d turns, %d of %d copies kept", len(angles), kept, len(X_sym))
    timings["symmetry"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - start
    return collector.result(timings)
