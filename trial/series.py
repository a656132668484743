"""A series of trials as ``apps/run_grasp_trial.py``, ``benchmarks/bench_trial.py`` and the
benchmark's units run them, on the twin or on the cell: per trial k (seed + k) on the twin
choose the object, place it, build a fresh twin (freed after the trial), record it in Meshcat
if asked; on the cell (:class:`CellStation`) the one connected runner, the object as it lies and
a fresh judge per trial; then run the trial, append it to the log and keep its artifacts. A
series on the cell ends at the first trial the cell stopped (``CellFaultError``)."""

from __future__ import annotations

import hashlib
import json
import logging
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from trial.log import TrialLog
from trial.run import TrialConfig, TrialResult, run_trial
from trial.setup import (
    ObjectChoice,
    check_object,
    choose_object,
    place_object,
    trial_context,
)
from trial.stop import ABORTED_STAGE, StopRequest

if TYPE_CHECKING:
    from station.twin.runner import StationSimulation

__all__ = ["CellStation", "SeriesConfig", "SeriesTrial", "TrialOutcome", "finished_trials",
           "run_series", "run_series_trial"]

LOGGER = logging.getLogger(__name__)


@dataclass
class SeriesConfig:
    scenario_name: str = "default"
    object: str | None = None
    """Object name, ``'random'`` (drawn per trial from ``object_set``/``split``) or None (the
    scenario's object)."""
    object_set: str = "primitives"
    split: str | None = None
    random_pose: bool | None = None
    """Seeded random upright pose; None: when ``object`` is given."""
    trials: int = 1
    seed: int = 0
    trial: TrialConfig = None
    record: Path | None = None
    """Meshcat HTML recording of trial 0 (trial k > 0: suffix ``_k``)."""
    artifacts: Path | None = None
    placement_draws: int = 20
    """Random poses drawn until one does not collide with the board or the robot."""
    resume: bool = False
    """Skip the trials k of this series (same :meth:`key`) that the log already holds with a
    verdict; aborted ones run again."""

    def key(self) -> str:
        """What identifies the series in the log: everything that decides its trials but their
        number (so a series can be extended) and the outputs; of the grasp source its name and
        the options that are set (``SourceSpec.key_fields``) over :data:`KEY_SOURCE_FIELDS`."""
        trial = self.trial or TrialConfig()
        fields = {"scenario": self.scenario_name, "object": self.object,
                  "set": self.object_set, "split": self.split, "random_pose": self.random_pose,
                  "seed": self.seed, **KEY_SOURCE_FIELDS, **trial.source.key_fields(),
                  "oracle": trial.oracle_perception}
        text = json.dumps(fields, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


KEY_SOURCE_FIELDS = {"sa_iterations": None, "checkpoint": None, "grasps": None}
"""Every series key holds these, None unless the source's options set them: the keys were made
so when the trial's settings held them for every source, and a series logged then must keep
its key (``--resume``)."""


@dataclass
class CellStation:
    """A series on the cell: the connected ``runner`` (``station.protocols.StationRunner``),
    the object as the log names it (``choice``) and ``judge()``, a new judge for each trial
    (``trial.judge``)."""

    runner: object
    choice: ObjectChoice
    judge: Callable[[], object]


@dataclass
class TrialOutcome:
    trial_id: int
    choice: ObjectChoice
    result: TrialResult
    wall_time: float
    """[s] of the whole trial, set-up included."""


def _record_path(base: Path | None, k: int) -> Path | None:
    if base is None or k == 0:
        return base
    return base.with_name(f"{base.stem}_{k}{base.suffix}")


def _choice(config: SeriesConfig, scenario, rng) -> ObjectChoice:
    obj = scenario.object
    if config.object is None:
        if obj.set == "primitives":
            return choose_object(obj.name, obj.set, None, obj.resolved_root(), rng)
        return ObjectChoice(obj.set, obj.name, None)
    return choose_object(config.object, config.object_set, config.split, obj.resolved_root(),
                         rng)


def _placed(base_scenario, choice, rng, meshcat, draws: int):
    """Place the object (redrawing a random pose that collides with the board or robot) and
    build the twin."""
    from station.scene_object import ObjectPlacementError
    from station.twin.runner import StationSimulation

    for attempt in range(draws if rng is not None else 1):
        scenario = place_object(base_scenario, choice, rng)
        try:
            return scenario, StationSimulation(scenario, meshcat=meshcat)
        except ObjectPlacementError as error:
            if rng is None or attempt == draws - 1:
                raise
            LOGGER.info("redrawing the object pose: %s", error)
    raise AssertionError("unreachable")


class _Recorder:
    """Meshcat recording of one trial, written to ``path`` and/or kept for the artifacts."""

    def __init__(self, sim: StationSimulation, meshcat, path: Path | None, keep: bool):
        from pydrake.geometry import MeshcatVisualizer

        self.meshcat, self.path = meshcat, path
        self.active = meshcat is not None and (path is not None or keep)
        self.visualizers = [s for s in sim.station.GetSystems()
                            if isinstance(s, MeshcatVisualizer)] if self.active else []
        for v in self.visualizers:
            v.StartRecording()

    def finish(self) -> str | None:
        if not self.active:
            return None
        for v in self.visualizers:
            v.StopRecording()
            v.PublishRecording()
        html = self.meshcat.StaticHtml()
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(html)
            LOGGER.info("recording written to %s", self.path)
        return html


@dataclass
class SeriesTrial:
    """Trial ``k`` of a series, run but not logged (``run_series`` logs it)."""

    choice: ObjectChoice
    result: TrialResult
    hand: object
    """The planner's hand model, to share with the next trial."""
    grasp_source: str
    html: str | None
    """The Meshcat recording, when one was made."""


def run_series_trial(base_scenario, config: SeriesConfig, k: int, completer=None, hand=None,
                     meshcat=None, stop: StopRequest | None = None,
                     cell: CellStation | None = None, source=None) -> SeriesTrial:
    """Trial ``k`` of the series ``config``: on the twin its object and pose drawn from seed
    ``config.seed + k`` and the twin built (and freed after), on the ``cell`` its runner and
    a new judge; the trial run with seed ``config.seed + k``; its record carries
    ``series_key`` and ``series_k``; ``source``: a grasp source made elsewhere
    (``run_trial``). Nothing is logged."""
    stop = stop or StopRequest()
    seed = config.seed + k
    trial_config = config.trial or TrialConfig()
    trial_config = TrialConfig(**{**trial_config.__dict__, "seed": seed})
    if cell is not None:
        context = trial_context(base_scenario, config.scenario_name, cell.choice, completer,
                                hand)
        result = run_trial(cell.runner, context, trial_config, judge=cell.judge(), stop=stop,
                           source=source)
        result.record.series_key, result.record.series_k = config.key(), k
        return SeriesTrial(cell.choice, result, context.hand, result.record.grasp_source, None)
    rng = np.random.default_rng(seed)
    choice = _choice(config, base_scenario, rng)
    check_object(choice, base_scenario)
    random_pose = config.random_pose
    if random_pose is None:
        random_pose = config.object is not None
    if meshcat is not None:
        meshcat.Delete()
    scenario, sim = _placed(base_scenario, choice, rng if random_pose else None, meshcat,
                            config.placement_draws)
    recorder = _Recorder(sim, meshcat, _record_path(config.record, k),
                         keep=config.artifacts is not None)
    context = trial_context(scenario, config.scenario_name, choice, completer, hand)
    try:
        result = run_trial(sim, context, trial_config, stop=stop, source=source)
        result.record.series_key, result.record.series_k = config.key(), k
        if recorder.active:
            from trial.overlay import draw_trial_overlay
            draw_trial_overlay(meshcat, result, context.hand)
        html = recorder.finish()
    finally:
        sim.close()  # a long series in one process stays flat in memory (station.twin.lifetime)
    return SeriesTrial(choice, result, context.hand, result.record.grasp_source, html)


def finished_trials(log: TrialLog, key: str) -> dict[int, int]:
    """{k: trial id} of the trials of series ``key`` in ``log`` that reached a verdict."""
    return {int(row.series_k): row.id for row in log.trials(series_key=key)
            if row.failed_stage != ABORTED_STAGE}


def run_series(base_scenario, config: SeriesConfig, log: TrialLog, completer=None,
               meshcat=None, stop: StopRequest | None = None,
               cell: CellStation | None = None, source=None) -> Iterator[TrialOutcome]:
    """Run ``config.trials`` trials on the twin, or with ``cell`` on the cell, yielding each
    as it is logged. With ``config.resume`` the trials the log already holds
    (``finished_trials``) are skipped. ``stop`` (``trial.stop``): a requested stop ends the
    current trial as aborted (it is logged) and the series after it. On the cell, a trial the
    cell stopped (its record's ``extra["cell_fault"]``) is yielded, then the series raises
    ``station.errors.CellFaultError``. ``source``: one grasp source made elsewhere, used by
    every trial (``run_trial``)."""
    from trial.artifacts import write_artifacts

    stop = stop or StopRequest()
    key = config.key()
    done = finished_trials(log, key) if config.resume else {}
    if done:
        LOGGER.warning("resuming series %s: %d of its %d trials are in the log", key,
                       sum(k < config.trials for k in done), config.trials)
    hand = None
    for k in range(config.trials):
        if k in done:
            continue
        if stop.requested:
            break
        start = time.perf_counter()
        trial = run_series_trial(base_scenario, config, k, completer, hand, meshcat, stop, cell,
                                 source)
        hand = trial.hand
        trial_id = log.append(trial.result.record)
        if config.artifacts is not None:
            write_artifacts(config.artifacts / f"trial_{trial_id:05d}", trial.result,
                            trial.choice.name, trial.grasp_source, trial.html)
        yield TrialOutcome(trial_id, trial.choice, trial.result, time.perf_counter() - start)
        if cell is not None and trial.result.record.extra.get("cell_fault"):
            from station.errors import CellFaultError

            raise CellFaultError(f"trial {trial_id} was stopped by the cell "
                                 f"({trial.result.reason}); the arm holds: fix the cause "
                                 "before the next series")
