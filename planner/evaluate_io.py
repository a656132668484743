"""Grasp files annotated with evaluation results (contacts, epsilon, volume, interpenetration)."""

from __future__ import annotations

import math

from planner.close_hand import STOP_REASONS
from planner.evaluate import EvaluationConfig, GraspEvaluation
from planner.grasp_io import Grasp, GraspSet


def annotated_grasps(grasps: GraspSet, ev: GraspEvaluation, link_names: tuple[str, ...],
                     config: EvaluationConfig) -> GraspSet:
    """A copy of ``grasps`` with q replaced by the evaluated joints and scores/contacts set."""
    X, _ = grasps.arrays()
    out = []
    for i, g in enumerate(grasps.grasps):
        quality, contacts = ev.quality[i], ev.contacts[i]
        scores = dict(g.scores)
        volume = None if math.isnan(quality.volume) else quality.volume  # not computed
        scores.update(epsilon=quality.epsilon, volume=volume,
                      force_closure=quality.force_closure, quality_status=quality.status,
                      interpenetration_cm3=float(ev.interpenetration_cm3[i]),
                      n_contacts=int(len(contacts.link)), mu=config.quality.mu)
        extra = dict(g.extra)
        if ev.close is not None:
            scores["close_hand_ok"] = bool(ev.close.success[i])
            extra["q_before_close"] = g.q.tolist()
            extra["finger_stop"] = [STOP_REASONS[r] for r in ev.close.stop_reason[i]]
        records = [{"point": contacts.points[k].tolist(), "normal": contacts.normals[k].tolist(),
                    "link": link_names[contacts.link[k]],
                    "distance": float(contacts.distance[k])} for k in range(len(contacts.link))]
        out.append(Grasp(X[i], ev.q[i].copy(), g.grasp_class, scores, records, extra))
    meta = dict(grasps.metadata)
    meta["evaluation"] = {"close_hand": config.close_hand, "mu": config.quality.mu,
                          "contact_distance_m": config.contact.contact_distance,
                          "timings_s": ev.timings}
    return GraspSet(out, dict(grasps.object), grasps.source, meta)
