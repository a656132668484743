"""Validation of Multi-FinGAN during training with the project's own grasp metrics, as the
trial sees grasps: sampled for one view of each held-out object with their approaches over the
cap above the table, refined, then closed from the pre-grasp and scored by
``planner.evaluate_grasps`` (close-hand stopping on the table as on the object, 6-D epsilon at
the pads' friction, interpenetration) on the object's true mesh resting upright on the table;
grasps whose arrival posture would reach into the table count with epsilon 0 (the trial
cannot execute them)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from grasp_data.config import GraspSearchConfig
from grasp_data.table_checks import arrival_clear, upright_table_plane
from models.multifingan.data import TrainingSet
from models.multifingan.model import MultiFinGan
from planner.evaluate import EvaluationConfig, ObjectInfo, evaluate_grasps
from planner.hand import PlannerHand
from planner.sdf_grid import ObjectSdf

__all__ = ["multifingan_validator", "validate_multifingan"]

_SEARCH = GraspSearchConfig()
"""The data's arrival check (pre-grasp gap, approach back-off, table clearance)."""


@lru_cache(maxsize=1)
def _hand() -> PlannerHand:
    return PlannerHand()


def _object_info(data: TrainingSet, o: int, cache: dict[int, ObjectInfo] | None
                 ) -> ObjectInfo:
    if cache is None:
        return ObjectInfo.from_sdf(ObjectSdf.from_mesh(data.meshes[o]))
    if o not in cache:
        cache[o] = ObjectInfo.from_sdf(ObjectSdf.from_mesh(data.meshes[o]))
    return cache[o]


def validate_multifingan(model: MultiFinGan, data: TrainingSet, objects: int | None = None,
                         grasps: int | None = None, seed: int = 0,
                         cache: dict[int, ObjectInfo] | None = None) -> dict:
    """On ``objects`` objects of ``data`` (one view each, the first): ``grasps`` sampled,
    refined grasps evaluated as the module docstring says; mean epsilon and interpenetration of
    the ``top_k`` best, the share with force closure that the trial could execute, the share
    whose arrival posture clears the table, and the classifier's F1 on those views."""
    t = model.config.training
    objects = min(objects or t.val_objects, len(data.names))
    grasps = grasps or t.val_grasps
    rng = np.random.default_rng(seed)
    hand = _hand()
    evaluation = EvaluationConfig(close_hand=True, workers=1)
    tops, interps, closure, shares, tp, fp, fn = [], [], [], [], 0, 0, 0
    first_view = {}
    for v, o in enumerate(data.view_object.tolist()):
        first_view.setdefault(o, v)
    chosen = sorted(first_view)[:objects]
    for o in chosen:
        v = first_view[o]
        X_OV = data.X_OV[v:v + 1].numpy()
        up_V = X_OV[:, :3, :3].transpose(0, 2, 1) @ np.array([0.0, 0.0, 1.0])  # upright views
        sampled = model.sample(data.images[v:v + 1].float().numpy(),
                               data.centre_C[v:v + 1].numpy(), data.extent[v:v + 1].numpy(),
                               X_OV, data.volumes.subset([o]), grasps, rng, up_V)
        info = _object_info(data, o, cache)
        plane = upright_table_plane(data.meshes[o].vertices)
        ev = evaluate_grasps(hand, info, sampled.X_OH, sampled.q_pregrasp, evaluation, plane)
        feasible = arrival_clear(hand, plane, sampled.X_OH, np.asarray(ev.q), _SEARCH)
        epsilon = np.where(feasible, ev.epsilon, 0.0)
        order = np.argsort(-epsilon)[:t.top_k]
        tops.append(float(np.mean(epsilon[order])))
        interps.append(float(np.mean(ev.interpenetration_cm3[order])))
        closure.append(float(np.mean(ev.force_closure & feasible)))
        shares.append(float(np.mean(feasible)))
        predicted = sampled.class_probability[0] > 0.5
        truth = data.class_vector[o].numpy() > 0.5
        tp, fp, fn = tp + int(np.sum(predicted & truth)), fp + int(np.sum(predicted & ~truth)), \
            fn + int(np.sum(~predicted & truth))
    f1 = 2 * tp / max(1, 2 * tp + fp + fn)
    return {"val_top_epsilon": float(np.mean(tops)),
            "val_top_interpenetration_cm3": float(np.mean(interps)),
            "val_force_closure": float(np.mean(closure)), "val_class_f1": f1,
            "val_table_feasible": float(np.mean(shares)), "val_objects": len(chosen)}


def multifingan_validator(data: TrainingSet, seed: int = 0):
    """A ``train`` validator scoring each epoch on ``data`` (the val split)."""
    cache: dict[int, ObjectInfo] = {}  # the objects' SDFs, built once

    def validator(model: MultiFinGan) -> dict:
        return validate_multifingan(model, data, seed=seed, cache=cache)
    return validator
