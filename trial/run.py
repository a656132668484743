"""One grasp trial on the station, stage by stage:

capture -> segment -> complete -> grasp source -> evaluate and rank -> plan -> execute -> judge

Each stage is timed; the first one that fails ends the trial with its stage and reason. A stage
that raises (a computation failed, as opposed to finding nothing) also ends it, with the
reason ``error: <type>: <message>`` and ``extra["error"]`` set, so a series goes on. Only
the judge (and ``oracle_perception``, a debugging mode logged as such) reads ``sim.*`` ports.
The result carries a :class:`trial.log.TrialRecord` ready for the trial log.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np

from cell.errors import ComputationStopped
from models.shape_completion.inference import ShapeCompleter
from motion.model import PlanningModel
from motion.plan import GraspCandidate, MotionPlanConfig, PlanResult, plan_grasp_motion
from perception import Plane
from planner.evaluate import EvaluationConfig
from planner.hand import PlannerHand
from planner.quality import QualityConfig
from planner.ranking import RankingConfig
from station.errors import CellFaultError
from station.protocols import SimulatedStationRunner, StationRunner
from station.scenario import Scenario
from station.streaming import CommandStream
from station.twin.settle import SettleConfig, settle_object
from trial.evaluation import (
    RankedCandidates,
    evaluate_candidates,
    object_info,
    passed_over,
    passed_over_text,
    source_table_plane,
)
from trial.execute import ExecutionConfig, ExecutionResult, execute_plan
from trial.grasp_sources import (
    CandidateSet,
    GraspSource,
    SourceContext,
    SourceSpec,
    SourceView,
    make_grasp_source,
)
from trial.judge import Judge, JudgeConfig, JudgeResult, SimJudge
from trial.log import TrialRecord
from trial.perception_stage import (
    Capture,
    ObjectEstimate,
    capture_frame,
    estimate_object,
    oracle_estimate,
)
from trial.stop import ABORTED_STAGE, StopRequest, TrialAborted

__all__ = ["STAGES", "TrialConfig", "TrialContext", "TrialResult", "run_trial"]

LOGGER = logging.getLogger(__name__)
STAGES = ("perception", "completion", "grasp_source", "evaluation", "planning", "execution",
          "judge")


@dataclass
class TrialConfig:
    source: SourceSpec = field(default_factory=SourceSpec)
    """The grasp source and its options (``trial.grasp_sources``; default ``sa`` with
    GraspIt!'s full schedule)."""
    seed: int = 0
    oracle_perception: bool = False
    camera: str = "camera0"
    settle: SettleConfig = field(default_factory=SettleConfig)
    """Before the capture the twin runs until the object is at rest on the table
    (``station.twin.settle``: at least ``min_time``, at most ``max_time``); on the cell, where
    the object was put down and lies still, ``min_time`` passes."""
    source_table_margin: float = 0.005
    """[m] the grasp source keeps the hand this far above the table plane (the planner pads
    hand-table pairs by 3 mm)."""
    plan: MotionPlanConfig = field(default_factory=MotionPlanConfig)
    ranking: RankingConfig = field(default_factory=RankingConfig)
    execution: ExecutionConfig = field(default_factory=ExecutionConfig)
    judge: JudgeConfig = field(default_factory=JudgeConfig)


@dataclass
class TrialContext:
    """What a trial needs besides the station: names for the log and the shared models."""

    scenario: Scenario
    scenario_name: str
    scenario_hash: str
    scenario_yaml: str
    """The scenario as YAML (stored with the trial so that it can be rebuilt and replayed)."""
    code_revision: str
    object_set: str
    object_name: str
    split: str | None
    completer: ShapeCompleter | None = None
    """Not needed with oracle perception."""
    hand: PlannerHand | None = None
    """The planner's hand model, shared between trials."""


@dataclass
class TrialResult:
    success: bool
    failed_stage: str | None
    reason: str | None
    record: TrialRecord | None
    """Set when the trial has ended (every trial, failed or not, has one)."""
    estimate: ObjectEstimate | None = None
    candidates: CandidateSet | None = None
    ranked: RankedCandidates | None = None
    plan: PlanResult | None = None
    execution: ExecutionResult | None = None
    judge: JudgeResult | None = None
    capture: Capture | None = None


class _Failed(Exception):
    def __init__(self, stage: str, reason: str):
        super().__init__(f"{stage}: {reason}")
        self.stage, self.reason = stage, reason


class _Trial:
    def __init__(self, sim: StationRunner, context: TrialContext, config: TrialConfig,
                 stop: StopRequest | None = None, source: GraspSource | None = None):
        self.sim, self.ctx, self.config = sim, context, config
        self.stop = stop or StopRequest()
        self.source = source
        self.times: dict[str, float] = {}
        self.out = TrialResult(False, None, None, None)
        self.extra: dict = {}
        self.current = STAGES[0]

    def should_stop(self) -> bool:
        """What the stages' long computations read (``should_stop``): the stop request."""
        return self.stop.requested

    def _stage(self, name: str, function):
        """``function()`` timed as stage ``name``, the stop checked before and after it; a
        computation in it that a stop ended (``ComputationStopped``, raised by what reads
        ``should_stop``) aborts the trial there."""
        self.stop.check(f"before {name}")
        self.current = name
        start = time.perf_counter()
        try:
            result = function()
        except ComputationStopped:
            self.stop.check(f"during {name}")  # TrialAborted: the stop that ended it
            raise  # stopped without a request: an error of the computation
        finally:
            self.times[name] = self.times.get(name, 0.0) + time.perf_counter() - start
        self.stop.check(f"after {name}")
        return result

    def perceive(self):
        sim, config = self.sim, self.config
        if isinstance(sim, SimulatedStationRunner):  # twin set-up, not a stage's compute
            try:
                settled = settle_object(sim, config.settle, lambda: self.stop.requested)
            except ComputationStopped:
                self.stop.check("while the object settled")
                raise
            self.extra["settle"] = {"at_rest": settled.at_rest, "time": settled.time,
                                    "moved": settled.moved, "turned_deg": settled.turned_deg}
        else:
            sim.advance(config.settle.min_time)
        if config.oracle_perception:
            estimate = self._stage("perception", lambda: oracle_estimate(
                sim, self.ctx.scenario.object))
        else:
            capture = self._stage("perception", lambda: capture_frame(sim, config.camera))
            self.out.capture = capture
            estimate = estimate_object(capture, self.ctx.completer)
            self.times["perception"] += estimate.timings.get("segmentation", 0.0)
            self.times["completion"] = estimate.timings.get("completion", 0.0)
        self.out.estimate = estimate
        if not estimate.success:
            stage = "completion" if estimate.status.startswith("completion") else "perception"
            raise _Failed(stage, estimate.status)
        return estimate

    def grasps(self, estimate):
        config = self.config
        mu = self.ctx.scenario.contact.mu_grasp
        source = self.source if self.source is not None else make_grasp_source(
            config.source, SourceContext(config.seed, self.ctx.hand, mu,
                                         should_stop=self.should_stop))
        self.ctx.hand = source.hand

        plane = None if estimate.segmentation is None else estimate.segmentation.plane
        if plane is None:  # oracle perception: the scenario's table height
            plane = Plane(np.array([0.0, 0.0, 1.0]), -self.ctx.scenario.object.table_z)
        X_WO = estimate.X_WO.GetAsMatrix4()
        table_O = source_table_plane(X_WO, plane, config.source_table_margin)

        seg = estimate.segmentation
        view = None if seg is None or seg.crop_rgbd is None else SourceView(
            seg.crop_rgbd, seg.crop_mask, self.out.capture.X_WC, X_WO)

        def generate():
            info = object_info(estimate.mesh_O, self.should_stop)
            return info, source.generate(info, table_O, view=view)

        info, candidates = self._stage("grasp_source", generate)
        self.out.candidates = candidates
        if not candidates.success:
            raise _Failed("grasp_source", candidates.status)
        evaluation = EvaluationConfig(close_hand=True, quality=QualityConfig(mu=mu))
        ranked = self._stage("evaluation", lambda: evaluate_candidates(
            source.hand, info, candidates, X_WO, plane, config.plan.pregrasp_distance,
            config.ranking, evaluation, self.should_stop))
        self.out.ranked = ranked
        LOGGER.info("evaluation (mu %.2f): %d candidates, %d with force closure, %d to try", mu,
                    len(ranked.epsilon), int(ranked.evaluation.force_closure.sum()),
                    len(ranked.order))
        if len(ranked.order) == 0:
            raise _Failed("evaluation", f"all {len(candidates.X_OH)} candidates reach below "
                                        "the table plane")
        return candidates, ranked

    def plan(self, estimate: ObjectEstimate, candidates: CandidateSet, ranked: RankedCandidates,
             q_start: np.ndarray) -> tuple[PlanningModel, PlanResult]:
        scenario = self.ctx.scenario

        def run():
            model = PlanningModel.for_scenario(scenario, estimate.mesh_O, estimate.X_WO)
            cands = [GraspCandidate(candidates.X_OH[i], candidates.q_pregrasp[i],
                                    ranked.q_grasp[i]) for i in range(len(candidates.X_OH))]
            plan_config = self.config.plan
            if candidates.preshape_openings is not None:  # the source's own pre-shapes
                plan_config = replace(plan_config,
                                      preshape_openings=tuple(candidates.preshape_openings))
            return model, plan_grasp_motion(model, q_start, estimate.X_WO, cands,
                                            ranked.order, plan_config,
                                            should_stop=self.should_stop)

        model, plan = self._stage("planning", run)
        self.out.plan = plan
        failed = len(plan.attempts)  # the attempts that failed, before the one that worked
        LOGGER.info("planning: %s in %.1f s: %s", plan.status, plan.timings.get("total", 0.0),
                    f"candidate {plan.chosen_index} ({failed} failed attempts before it), "
                    f"{plan.duration:.1f} s of arm motion" if plan.success
                    else f"{failed} failed attempts")
        self.extra["plan"] = {"status": plan.status, "phases": plan.phases,
                              "attempts": plan.attempts, "timings": plan.timings,
                              "arm_motion_duration": plan.duration if plan.success else None}
        if plan.success:
            self.extra["plan"]["passed_over"] = summary = passed_over(
                ranked, plan.chosen_index, plan.attempts)
            LOGGER.info("planning: %s", passed_over_text(summary))
        if not plan.success:
            raise _Failed("planning", plan.status)
        return model, plan

    def execute(self, plan: PlanResult, stream: CommandStream, judge: Judge,
                q_pregrasp, q_arrival=None) -> None:
        self.extra["judge_kind"] = getattr(judge, "name", type(judge).__name__)
        if hasattr(judge, "expect") and self.out.ranked is not None:
            judge.expect(self.out.ranked.q_grasp[plan.chosen_index])  # where fingers meet it
        execution = self._stage("execution", lambda: execute_plan(
            self.sim, stream, plan, q_pregrasp, self.config.execution, judge, self.stop,
            q_arrival))
        self.out.execution = execution
        LOGGER.info("execution: %s, %.1f s simulated in %.1f s", execution.status,
                    execution.sim_time, execution.wall_time)
        self.extra["execution"] = {"status": execution.status, "phases": execution.phases,
                                   "sim_time": execution.sim_time,
                                   "tracking_error": execution.tracking_error}
        stream_stats = getattr(self.sim, "command_stream_stats", None)  # hardware only
        if stream_stats is not None:
            self.extra["command_stream"] = stream_stats()
        if not execution.success:  # what the judge saw until then is kept for analysis
            self.extra["judge"] = judge.result().to_json()
            raise _Failed("execution", execution.status)
        verdict = self._stage("judge", judge.result)
        self.out.judge = verdict
        self.extra["judge"] = verdict.to_json()
        if not verdict.success:
            raise _Failed("judge", verdict.status)


def run_trial(sim: StationRunner, context: TrialContext, config: TrialConfig = TrialConfig(),
              judge: Judge | None = None, stop: StopRequest | None = None,
              source: GraspSource | None = None) -> TrialResult:
    """Run one trial on ``sim`` (a fresh station runner). ``judge``: created before anything
    moves; default the twin's :class:`SimJudge` (``sim`` must then be a simulation), made once
    the object has come to rest before the capture (``TrialConfig.settle``). ``stop``
    (``trial.stop``) is checked between stages and execution phases and read inside the long
    computations (the grid build, the sources, the evaluation, IK and path searches, the
    motions): a requested stop ends the trial there with ``failed_stage`` ``aborted`` (not a
    verdict; the arm holds). ``source``:
    a grasp source made elsewhere, used instead of the one ``config.source`` names (the record
    names it by its ``name``, else by ``config.source``'s)."""
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    trial = _Trial(sim, context, config, stop, source)
    stream = CommandStream(sim, config.execution.period)
    if judge is None and not isinstance(sim, SimulatedStationRunner):
        raise TypeError("run_trial: give a judge for a station that is not simulated")
    failed = reason = None
    try:
        estimate = trial.perceive()
        if judge is None:  # it measures from where the object came to rest
            judge = SimJudge(sim, context.scenario.object.name, config.judge)
        candidates, ranked = trial.grasps(estimate)
        _, plan = trial.plan(estimate, candidates, ranked, stream.position)
        arrival = candidates.q_pregrasp[plan.chosen_index] \
            if candidates.close_from_pregrasp else None
        trial.execute(plan, stream, judge, plan.q_preshape, arrival)
    except _Failed as failure:
        failed, reason = failure.stage, failure.reason
        LOGGER.info("trial failed at %s: %s", failed, reason)
    except TrialAborted as aborted:
        failed, reason = ABORTED_STAGE, str(aborted)
        trial.extra["aborted"] = {"signal": aborted.signal_name, "where": aborted.where}
        LOGGER.warning("trial aborted: %s", reason)
    except Exception as error:  # a computation failed: logged as such, the series goes on
        failed, reason = trial.current, f"error: {type(error).__name__}: {error}"
        trial.extra["error"] = True
        trial.extra["error_type"] = type(error).__name__
        trial.extra["cell_fault"] = isinstance(error, CellFaultError)
        LOGGER.exception("trial stopped by an error in stage %s", failed)
    trial.out.success = failed is None
    trial.out.failed_stage, trial.out.reason = failed, reason
    trial.out.record = _record(trial, stream, started)
    return trial.out


def _source_name(trial: _Trial) -> str:
    return getattr(trial.source, "name", None) or trial.config.source.name


def _source_settings(trial: _Trial) -> dict:
    """The grasp source's own settings for the record (``SourceOptions.record``: SA's
    iterations, Multi-FinGAN's checkpoint and grasp count); none for a source given to
    :func:`run_trial` under another name than ``config.source``'s."""
    spec = trial.config.source
    return spec.options.record() if _source_name(trial) == spec.name else {}


def _record(trial: _Trial, stream: CommandStream, started: str) -> TrialRecord:
    out, ctx, config = trial.out, trial.ctx, trial.config
    chosen = epsilon = volume = closure = None
    index = out.plan.chosen_index if out.plan is not None else None
    if index is not None:
        X_OH = out.candidates.X_OH[index]
        chosen = {"X_OH": X_OH.tolist(), "q": out.ranked.q_grasp[index].tolist(),
                  "q_pregrasp": out.candidates.q_pregrasp[index].tolist(),
                  "q_preshape": out.plan.q_preshape.tolist(),
                  "q_arrival": out.candidates.q_pregrasp[index].tolist()
                  if out.candidates.close_from_pregrasp else None,
                  "X_WO_estimate": out.estimate.X_WO.GetAsMatrix4().tolist(),
                  "rank": int(np.flatnonzero(out.ranked.order == index)[0])}
        epsilon = float(out.ranked.epsilon[index])
        volume = float(out.ranked.interpenetration_cm3[index]) * 1e-6
        closure = bool(out.ranked.evaluation.force_closure[index])
    t, Q = stream.arrays()
    moved = bool(np.any(np.abs(Q - Q[0]) > 0.0))
    return TrialRecord(
        object_name=ctx.object_name, object_set=ctx.object_set, split=ctx.split,
        grasp_source=_source_name(trial), seed=config.seed, scenario_name=ctx.scenario_name,
        scenario_hash=ctx.scenario_hash, code_revision=ctx.code_revision, success=out.success,
        failed_stage=out.failed_stage, reason=out.reason, stage_times=dict(trial.times),
        chosen_grasp=chosen, chosen_index=index, epsilon=epsilon, interpenetration=volume,
        force_closure=closure, mu=ctx.scenario.contact.mu_grasp,
        num_candidates=0 if out.candidates is None else len(out.candidates.X_OH),
        oracle_perception=config.oracle_perception,
        hardware=not isinstance(trial.sim, SimulatedStationRunner),
        trajectory_t=t, trajectory_q=Q, extra={**trial.extra, "arm_moved": moved,
                                               **_source_settings(trial),
                                               "completion": None if config.oracle_perception
                                               or ctx.completer is None
                                               else ctx.completer.name,
                                               "scenario_yaml": ctx.scenario_yaml},
        started_at=started)
