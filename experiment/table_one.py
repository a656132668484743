"""One unit's Table I metrics from its grasps (``grasp_data.sampling.ViewGrasps``, in the true
object frame), in two versions, and what its grasps look like:

- **the paper's Table I**: every grasp closed (close-hand) on the true mesh, no table: the mean
  epsilon and interpenetration [cm^3] of the 10 best by epsilon and the force-closure share
  (:func:`top_k`);
- **Table I as the trial filters** (``table``): only the grasps the trial would try, those whose
  hand, at the source's posture, stays above the table by ``RankingConfig.min_table_height`` at
  the grasp pose and at the pre-grasp pose ``MotionPlanConfig.pregrasp_distance`` back
  (``trial.evaluation.hand_heights``, as ``evaluate_candidates`` filters), closed on the true
  mesh with the true table plane stopping the fingers: their count and share, top-10 epsilon
  and interpenetration among them (epsilon 0 when none is feasible: nothing the trial could
  try) and their force-closure share;
- **shapes** (``experiment.grasp_shapes``) of the paper's closed grasps.

The true table is the plane ``z = scenario.object.table_z`` (world up +z) under the object at
each view's pose ``X_WO``; views place the object upright (uniform yaw), so every view gives
the same plane in O, which is checked."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from experiment.config import BenchmarkError

__all__ = ["TableOneConfig", "measure_grasps", "top_k", "true_table_plane"]


@dataclass(frozen=True)
class TableOneConfig:
    k: int = 10
    """The best ``k`` grasps by epsilon are averaged [-]."""
    pregrasp_distance: float | None = None
    """[m] the pre-grasp pose's back-off along -z_H (None: the trial's,
    ``MotionPlanConfig.pregrasp_distance``)."""
    min_table_height: float | None = None
    """[m] least hand height above the table for a grasp to be tried (None: the trial's,
    ``RankingConfig.min_table_height``)."""
    plane_tolerance: float = 1e-6
    """[m] (and [-] for the normal) the views' table planes in O may differ by."""

    def resolved(self) -> TableOneConfig:
        from trial.run import TrialConfig

        trial = TrialConfig()
        return TableOneConfig(
            self.k,
            trial.plan.pregrasp_distance if self.pregrasp_distance is None
            else self.pregrasp_distance,
            trial.ranking.min_table_height if self.min_table_height is None
            else self.min_table_height,
            self.plane_tolerance)


def top_k(evaluation, k: int = 10) -> dict:
    """Mean epsilon and interpenetration [cm^3] of the ``k`` best by epsilon; the share with
    force closure over all grasps."""
    order = np.argsort(-evaluation.epsilon)[:k]
    return {"eps10": float(np.mean(evaluation.epsilon[order])),
            "int10_cm3": float(np.mean(evaluation.interpenetration_cm3[order])),
            "fc_share": float(np.mean(evaluation.force_closure))}


def _world_table(table_z: float):
    from perception.plane import Plane

    return Plane(np.array([0.0, 0.0, 1.0]), -float(table_z))


def true_table_plane(views, indices, table_z: float,
                     tolerance: float = TableOneConfig.plane_tolerance) -> np.ndarray:
    """``(nx, ny, nz, offset)`` in the true frame O of the table under the object, from the
    views ``indices`` (their ``X_WO``); they must agree to ``tolerance``."""
    from trial.evaluation import table_plane_in_object

    planes = [table_plane_in_object(np.asarray(views[i].X_WO, float), _world_table(table_z))
              for i in indices]
    spread = np.max(np.abs(np.array(planes) - planes[0]))
    if spread > tolerance:
        raise BenchmarkError(f"the views rest the object differently (table planes in O differ "
                             f"by {spread:.3g}); Table I's table metrics need one resting pose")
    return planes[0]


def _feasible(hand, grasps, views, table_z: float, config: TableOneConfig) -> np.ndarray:
    """Per grasp: the trial's table filter (module docstring), each at its view's pose."""
    from trial.evaluation import hand_heights

    plane = _world_table(table_z)
    low = np.full(len(grasps), -np.inf)
    for i in np.unique(grasps.view):
        mine = grasps.view == i
        X_WO = np.asarray(views[int(i)].X_WO, dtype=float)
        X, q = grasps.X_OH[mine], grasps.q_pregrasp[mine]
        low[mine] = np.minimum(
            hand_heights(hand, X, q, X_WO, plane),
            hand_heights(hand, X, q, X_WO, plane, config.pregrasp_distance))
    return low > config.min_table_height


def _table_metrics(hand, info, grasps, feasible, table_O, config, evaluation) -> dict:
    from planner.evaluate import evaluate_grasps

    n = int(feasible.sum())
    out = {"grasps": len(grasps), "feasible": n, "feasible_share": n / len(grasps)}
    if n == 0:
        return {**out, "eps10": 0.0, "int10_cm3": None, "fc_share": None, "evaluate_s": 0.0}
    t = time.perf_counter()
    ev = evaluate_grasps(hand, info, grasps.X_OH[feasible], grasps.q_pregrasp[feasible],
                         evaluation, table_O)
    return {**out, **top_k(ev, config.k), "evaluate_s": time.perf_counter() - t}


def measure_grasps(hand, info, grasps, views, table_z: float,
                   config: TableOneConfig = TableOneConfig()) -> dict:
    """The unit's Table I metrics (module docstring) of ``grasps`` (at least one) on the true
    mesh ``info`` (``planner.evaluate.ObjectInfo``, true frame), ``views`` the unit's views
    (``grasps.view`` indexes them), ``table_z`` [m] the scenario's table height."""
    from experiment.grasp_shapes import shape_counts
    from planner.evaluate import EvaluationConfig, evaluate_grasps

    config = config.resolved()
    evaluation = EvaluationConfig(close_hand=True, workers=1)
    t = time.perf_counter()
    paper = evaluate_grasps(hand, info, grasps.X_OH, grasps.q_pregrasp, evaluation)
    out = {"grasps": len(grasps), "evaluate_s": time.perf_counter() - t,
           **top_k(paper, config.k)}
    table_O = true_table_plane(views, np.unique(grasps.view).tolist(), table_z,
                               config.plane_tolerance)
    feasible = _feasible(hand, grasps, views, table_z, config)
    out["table"] = _table_metrics(hand, info, grasps, feasible, table_O, config, evaluation)
    out["shape"] = shape_counts(hand, info.sdf, grasps.X_OH, paper, table_O[:3])
    return out
