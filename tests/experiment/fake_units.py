"""A stand-in for ``experiment.unit.run_unit`` that costs nothing: a logged unit whose figures
follow from its seed, so the runner's bookkeeping (resume, workers, Ray) is tested on its own.
Importable by the worker processes (spawn) and by Ray's workers."""

from __future__ import annotations

import os
import time

from experiment.config import BenchmarkConfig, Unit

SLEEP_ENV = "FAKE_UNIT_SLEEP"


def fake_record(unit: Unit, config: BenchmarkConfig, success: bool | None = None,
                eps: float | None = None):
    from trial.log import TrialRecord

    seed = unit.seed(config)
    record = TrialRecord(
        object_name=unit.object_name, object_set=unit.object_set, split=unit.split,
        grasp_source=unit.source, seed=seed, scenario_name=config.scenario, scenario_hash="0",
        code_revision="test", success=bool(seed % 2) if success is None else success,
        failed_stage=None, reason=None, stage_times={"planning": 1.0}, chosen_grasp=None,
        chosen_index=None, epsilon=None, interpenetration=None, num_candidates=0,
        oracle_perception=False, hardware=False, trajectory_t=None, trajectory_q=None)
    if not record.success:
        record.failed_stage, record.reason = "judge", "lift: dropped"
    eps = 0.1 + 0.01 * seed if eps is None else eps
    quality = {"status": "ok", "eps10": eps, "int10_cm3": 1.0, "fc_share": 0.5,
               "sample_s": 1.0, "evaluate_s": 0.1,
               "table": {"grasps": 10, "feasible": 5, "feasible_share": 0.5, "eps10": 0.8 * eps,
                         "int10_cm3": 1.0, "fc_share": 0.4}}
    settings = {"source": unit.source, "views": config.views,
                "role": config.role_of(unit.source)}
    if unit.source == "sa":
        iterations = config.spec_of("sa").options.iterations
        settings.update(sa_iterations=iterations or 40_000, sa_full_schedule=iterations is None)
    else:
        settings.update(grasps_per_view=config.grasps, checkpoint="models/checkpoints/x.pt",
                        checkpoint_epochs=200)
    record.extra["benchmark"] = {"unit": dict(vars(unit)), "key": unit.key,
                                 "config": config.key(),
                                 "config_fields": config.key_fields(), "quality": quality,
                                 "settings": settings, "unit_s": 0.0, "pid": os.getpid()}
    return record


def fake_unit(unit: Unit, config: BenchmarkConfig):
    time.sleep(float(os.environ.get(SLEEP_ENV, "0")))
    return fake_record(unit, config)


def failing_unit(unit: Unit, config: BenchmarkConfig):
    if unit.pose == 1:
        raise RuntimeError("a unit's bug")
    return fake_record(unit, config)
