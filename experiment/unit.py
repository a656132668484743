"""One unit of the benchmark: one object at one pose with one grasp source.

1. **Table I metrics.** ``views`` rendered views of the object through the twin's camera
   perception (segmentation, completion). The source samples on them: Multi-FinGAN ``grasps``
   per view, SA its schedule on the first usable view (each source warmed up once per process,
   so that first-call costs are not timed). Every grasp is evaluated with close-hand
   on the object's true mesh: 6-D epsilon, interpenetration, force closure. The unit keeps the
   mean of the 10 best by epsilon, the force-closure share and the times.
2. **Physics trial.** The stack's own trial in the twin with that source: camera perception,
   shape completion, sampling, evaluation, ranking, planning, execution (approach, close, lift,
   return, rotate +-90 deg) and the strict simulated judge. The object is at the unit's pose
   (seed ``seed + pose``, the same for every source).

:func:`run_unit` returns the trial's ``TrialRecord`` with the unit in ``extra["benchmark"]``:
the caller appends it to the trial log in one write, so a unit is either logged whole or not at
all.
"""

from __future__ import annotations

import logging
import time
from dataclasses import asdict

import numpy as np

from experiment.config import BenchmarkConfig, Unit, source_label

__all__ = ["run_unit", "top_k"]

_log = logging.getLogger(__name__)
_CACHE: dict = {}


def _cached(key, make):
    """Models shared by the units a process runs (loading them takes seconds)."""
    if key not in _CACHE:
        _CACHE[key] = make()
    return _CACHE[key]


def top_k(evaluation, k: int = 10) -> dict:
    """Mean epsilon and interpenetration [cm^3] of the ``k`` best by epsilon; the share with
    force closure over all grasps."""
    order = np.argsort(-evaluation.epsilon)[:k]
    return {"eps10": float(np.mean(evaluation.epsilon[order])),
            "int10_cm3": float(np.mean(evaluation.interpenetration_cm3[order])),
            "fc_share": float(np.mean(evaluation.force_closure))}


def _base_scenario(config: BenchmarkConfig, unit: Unit):
    import dataclasses
    from pathlib import Path

    from station.scenario import ObjectConfig, load_scenario

    base = load_scenario(config.scenario)
    root = str(Path(config.objects_root).resolve())
    obj = base.object or ObjectConfig()
    return dataclasses.replace(base, object=dataclasses.replace(
        obj, set=unit.object_set, name=unit.object_name, root=root))


def _quality(config: BenchmarkConfig, unit: Unit, base, completer, hand) -> dict:
    from grasp_data.config import ViewConfig
    from grasp_data.errors import GraspDataError
    from grasp_data.sampling import sample_on_views
    from grasp_data.views import render_view
    from planner.evaluate import EvaluationConfig, ObjectInfo, evaluate_grasps
    from planner.sdf_grid import ObjectSdf
    from trial.perception_stage import true_object_mesh
    from trial.setup import choose_object

    seed = unit.seed(config)
    rng = np.random.default_rng(seed)
    choice = choose_object(unit.object_name, unit.object_set, unit.split, base.object.root, rng)
    t = time.perf_counter()
    views = [render_view(base, choice, completer, rng, ViewConfig(count=config.views))
             for _ in range(config.views)]
    out = {"views": config.views, "views_ok": sum(v.ok for v in views),
           "render_s": time.perf_counter() - t}
    source = source_label(unit.source)
    model = None
    if source == "multifingan":
        from models.multifingan import DEFAULT_CHECKPOINT, MultiFinGan
        checkpoint = config.checkpoint_of(unit.source) or str(DEFAULT_CHECKPOINT)
        model = _cached(("multifingan", checkpoint), lambda: MultiFinGan.load(checkpoint))
    try:
        if ("warm", source) not in _CACHE:  # first-call costs (torch, numba's JIT) are not timed
            sample_on_views(source, views[:1], 2, seed, model, sa_iterations=50,
                            mu=base.contact.mu_grasp, hand=hand)
            _CACHE[("warm", source)] = True
        grasps = sample_on_views(source, views, config.grasps, seed, model,
                                 sa_iterations=config.sa_iterations, mu=base.contact.mu_grasp,
                                 hand=hand)
    except GraspDataError as error:
        return {**out, "status": f"no grasps: {error}"}
    info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(true_object_mesh(base.object)))
    t = time.perf_counter()
    evaluation = evaluate_grasps(hand, info, grasps.X_OH, grasps.q_pregrasp,
                                 EvaluationConfig(close_hand=True, workers=1))
    out.update(status="ok", grasps=len(grasps),
               sample_s=grasps.timings.get("sample_and_refine", grasps.timings.get("sample")),
               evaluate_s=time.perf_counter() - t, **top_k(evaluation))
    return out


def run_unit(unit: Unit, config: BenchmarkConfig):
    """The unit's ``TrialRecord`` (module docstring). A unit without physics trial
    (``config.physics_trial`` False) still returns a record: a trial that did not run
    (``failed_stage`` ``"not_run"``), so the log holds the unit."""
    from models.shape_completion import DEFAULT_COMPLETION, make_completer
    from planner.hand import PlannerHand
    from trial.run import TrialConfig
    from trial.series import SeriesConfig, run_series_trial

    start = time.perf_counter()
    completer = _cached("completer", lambda: make_completer(DEFAULT_COMPLETION))
    hand = _cached("hand", PlannerHand)
    base = _base_scenario(config, unit)
    quality = _quality(config, unit, base, completer, hand)
    source = source_label(unit.source)
    trial_config = TrialConfig(grasp_source=source, sa_iterations=config.sa_iterations,
                               checkpoint=config.checkpoint_of(unit.source))
    series = SeriesConfig(config.scenario, unit.object_name, unit.object_set, unit.split, True,
                          1, unit.seed(config), trial_config)
    if config.physics_trial:
        trial = run_series_trial(base, series, 0, completer, hand)
        record = trial.result.record
    else:
        record = _not_run(base, series, unit)
    record.extra["benchmark"] = {"unit": asdict(unit), "key": unit.key,
                                 "config": config.key(), "quality": quality,
                                 "unit_s": time.perf_counter() - start}
    _log.info("%s: quality %s, trial %s", unit.key, quality.get("status"),
              "success" if record.success else record.failed_stage)
    return record


NOT_RUN = "not_run"
"""``failed_stage`` of a unit whose physics trial was not asked for."""


def _not_run(base, series, unit: Unit):
    from trial.log import TrialRecord
    from trial.setup import ObjectChoice, trial_context

    context = trial_context(base, series.scenario_name,
                            ObjectChoice(unit.object_set, unit.object_name, unit.split))
    return TrialRecord(
        object_name=unit.object_name, object_set=unit.object_set, split=unit.split,
        grasp_source=series.trial.grasp_source, seed=series.seed,
        scenario_name=series.scenario_name, scenario_hash=context.scenario_hash,
        code_revision=context.code_revision, success=False, failed_stage=NOT_RUN,
        reason="physics trial not asked for", stage_times={}, chosen_grasp=None,
        chosen_index=None, epsilon=None, interpenetration=None, num_candidates=0,
        oracle_perception=False, hardware=False, trajectory_t=None, trajectory_q=None)
