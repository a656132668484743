"""One unit of the benchmark: one object at one pose with one grasp source.

1. **Table I metrics.** ``views`` rendered views of the object through the twin's camera
   perception (segmentation, completion). The trial's own grasp source (the registry, through
   ``grasp_data.sampling.ViewSampler``: the view's crop, its table plane, the completed mesh)
   samples on them with the unit's ``BenchmarkConfig.table_one_spec``: Multi-FinGAN ``grasps``
   per view, SA its schedule on the first usable view (each source warmed up once per process
   with ``SourceOptions.warm_up``, so that first-call costs are not timed). The
   grasps are scored on the object's true mesh (``experiment.table_one``): the paper's Table I
   (close-hand, no table: mean of the 10 best by epsilon, force-closure share), Table I as the
   trial filters (the grasps whose hand stays above the true table, closed with the table
   stopping the fingers) and the grasps' shapes (``experiment.grasp_shapes``). The unit keeps
   them with the times and the source's settings (``extra["benchmark"]["settings"]``).
2. **Physics trial.** The stack's own trial in the twin with that source
   (``BenchmarkConfig.spec_of``): camera perception,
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

from experiment.config import BenchmarkConfig, Unit

__all__ = ["run_unit"]

_log = logging.getLogger(__name__)
_CACHE: dict = {}


def _cached(key, make):
    """Models shared by the units a process runs (loading them takes seconds)."""
    if key not in _CACHE:
        _CACHE[key] = make()
    return _CACHE[key]


def _base_scenario(config: BenchmarkConfig, unit: Unit):
    import dataclasses
    from pathlib import Path

    from station.scenario import ObjectConfig, load_scenario

    base = load_scenario(config.scenario)
    root = str(Path(config.objects_root).resolve())
    obj = base.object or ObjectConfig()
    return dataclasses.replace(base, object=dataclasses.replace(
        obj, set=unit.object_set, name=unit.object_name, root=root))


def _sampler(config: BenchmarkConfig, unit: Unit, base, hand, warm_up: bool = False):
    """The unit's source on rendered views (``grasp_data.sampling.ViewSampler``: the trial's
    registry), kept per process: its sources (a checkpoint loaded once) serve every unit."""
    from grasp_data.sampling import ViewSampler

    spec = config.table_one_spec(unit.source)
    spec = spec.warm_up() if warm_up else spec
    mu = base.contact.mu_grasp
    return _cached(("sampler", spec, mu), lambda: ViewSampler(spec, mu, hand))


def _quality(config: BenchmarkConfig, unit: Unit, base, completer, hand) -> dict:
    from experiment.table_one import measure_grasps
    from grasp_data.config import RenderedViewConfig
    from grasp_data.errors import GraspDataError
    from grasp_data.views import render_view
    from planner.evaluate import ObjectInfo
    from planner.sdf_grid import ObjectSdf
    from trial.perception_stage import true_object_mesh
    from trial.setup import choose_object

    seed = unit.seed(config)
    rng = np.random.default_rng(seed)
    choice = choose_object(unit.object_name, unit.object_set, unit.split, base.object.root, rng)
    t = time.perf_counter()
    views = [render_view(base, choice, completer, rng, RenderedViewConfig(count=config.views))
             for _ in range(config.views)]
    out = {"views": config.views, "views_ok": sum(v.ok for v in views),
           "render_s": time.perf_counter() - t}
    try:
        key = ("warm", config.table_one_spec(unit.source).warm_up())
        if key not in _CACHE:  # first-call costs (torch, numba's JIT) are not timed
            first = [v for v in views if v.ok][:1]
            _sampler(config, unit, base, hand, warm_up=True).sample(first, seed)
            _CACHE[key] = True
        grasps = _sampler(config, unit, base, hand).sample(views, seed)
    except GraspDataError as error:
        return {**out, "status": f"no grasps: {error}"}
    out["source_metadata"] = grasps.metadata["source_metadata"]
    if len(grasps) == 0:
        return {**out, "status": "no grasps: " + "; ".join(
            f"view {f['view']}: {f['status']}" for f in grasps.metadata["failed"])}
    info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(true_object_mesh(base.object)))
    metrics = measure_grasps(hand, info, grasps, views, base.object.table_z)
    out.update(status="ok", sample_s=grasps.timings["sample_and_refine"],
               sample_timings_s=grasps.timings, **metrics)
    return out


def _settings(config: BenchmarkConfig, unit: Unit) -> dict:
    """The source's settings of the unit, for the report (``report.md``'s settings): what its
    options show (``SourceOptions.describe``: SA's iterations, Multi-FinGAN's checkpoint and
    its recorded epochs) and, for a source that samples a number of grasps per view, that
    number on Table I's views."""
    spec = config.spec_of(unit.source)
    out = {"source": unit.source, "views": config.views, "role": config.role_of(unit.source),
           **_cached(("settings", spec), spec.options.describe)}
    if config.table_one_spec(unit.source) != spec:
        out["grasps_per_view"] = config.grasps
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
    trial_config = TrialConfig(config.spec_of(unit.source))
    series = SeriesConfig(config.scenario, unit.object_name, unit.object_set, unit.split, True,
                          1, unit.seed(config), trial_config)
    if config.physics_trial:
        trial = run_series_trial(base, series, 0, completer, hand)
        record = trial.result.record
    else:
        record = _not_run(base, series, unit)
    record.extra["benchmark"] = {"unit": asdict(unit), "key": unit.key,
                                 "config": config.key(),
                                 "config_fields": config.key_fields(), "quality": quality,
                                 "settings": _settings(config, unit),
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
        grasp_source=series.trial.source.name, seed=series.seed,
        scenario_name=series.scenario_name, scenario_hash=context.scenario_hash,
        code_revision=context.code_revision, success=False, failed_stage=NOT_RUN,
        reason="physics trial not asked for", stage_times={}, chosen_grasp=None,
        chosen_index=None, epsilon=None, interpenetration=None, num_candidates=0,
        oracle_perception=False, hardware=False, trajectory_t=None, trajectory_q=None)
