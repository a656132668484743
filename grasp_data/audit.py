"""A physics audit of the training data: does a grasp the data teaches hold in the twin?

For each drawn grasp (``grasp_data.audit_draw``) one trial of ``trial.run``: the object placed
at the true pose of the view the grasp is audited in (the data's own resting pose), oracle
perception (the twin's true mesh and pose, so the audit measures the grasp and not the camera),
the grasp as the only candidate (``grasp_data.audit_source``: in the oracle's frame, opened by
the pre-grasp gap as Multi-FinGAN's grasps are), then the trial's own evaluation, table filter,
motion planning, execution and judge. Each trial goes to the trial log with its series key
(:func:`series_key`) and ``extra["audit"]`` (the grasp's key ``object/grasp``, its strata and
analytic quality, where it was placed, where its hand was in world), so an interrupted audit
resumes by key (:func:`audited`) and the report (``grasp_data.audit_report``) reads the log.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from grasp_data.audit_draw import AuditGrasp
from grasp_data.audit_source import DataGraspSource
from grasp_data.errors import GraspDataError
from models.multifingan.config import SamplingConfig
from trial.log import TrialLog
from trial.run import TrialConfig, TrialResult
from trial.stop import ABORTED_STAGE, StopRequest

__all__ = ["AuditConfig", "AuditOutcome", "audit_grasp", "audited", "cell_hash", "run_audit",
           "series_key"]

_log = logging.getLogger(__name__)

AUDIT_KIND = "grasp_data_audit"
"""``kind`` of the audit's series key and the name its trials' source is logged under."""


@dataclass(frozen=True)
class AuditConfig:
    """The audit's settings: the scenario (its name for the log), the pre-grasp gap [rad]
    that opens a grasp's closed posture (Multi-FinGAN's, ``SamplingConfig.pregrasp_gap``), the
    trial's settings (oracle perception is forced) and the object-set root."""

    scenario_name: str = "default"
    pregrasp_gap: float = SamplingConfig().pregrasp_gap
    trial: TrialConfig = field(default_factory=TrialConfig)
    objects_root: str = "data/objects"

    def __post_init__(self) -> None:
        if not self.pregrasp_gap >= 0.0:
            raise GraspDataError(f"pregrasp_gap must be >= 0 rad, got {self.pregrasp_gap}")


@dataclass
class AuditOutcome:
    """One audited grasp: the grasp, its logged trial id (None when it was not run: the
    placement of every view collided), the trial's result, wall time [s] of the whole grasp."""

    grasp: AuditGrasp
    trial_id: int | None
    result: TrialResult | None
    wall_time: float


def series_key(split: str, config: AuditConfig, scenario_hash: str) -> str:
    """What the audit's trials of one split share in the log: the split, the scenario (name
    and hash) and the pre-grasp gap; not the draw's seed or size, so that another draw of the
    same split reuses every grasp already audited."""
    fields = {"kind": AUDIT_KIND, "split": split, "scenario": config.scenario_name,
              "scenario_hash": scenario_hash, "pregrasp_gap": config.pregrasp_gap}
    return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:16]


def audited(log: TrialLog, key: str) -> dict[str, str]:
    """{grasp key: fingerprint} of the grasps of series ``key`` logged with a verdict (aborted
    trials are none: they run again)."""
    return {row.extra["audit"]["key"]: row.extra["audit"]["fingerprint"]
            for row in log.trials(series_key=key)
            if row.failed_stage != ABORTED_STAGE and "audit" in row.extra}


def _scenario(base, grasp: AuditGrasp, config: AuditConfig):
    """``base`` holding the grasp's object at the true pose of its view."""
    from pydrake.common.schema import Transform
    from pydrake.math import RigidTransform

    from station.scenario import ObjectConfig

    obj = dataclasses.replace(base.object or ObjectConfig(), set=grasp.set, name=grasp.object,
                              root=config.objects_root, random_on_table=None,
                              X_WO=Transform(RigidTransform(grasp.X_WO)))
    return dataclasses.replace(base, object=obj).validate()


def _settled(result: TrialResult) -> np.ndarray | None:
    """X_WO (4 x 4) of the object where the trial found it (after it settled), from the
    source's fit of the true mesh onto the oracle's (``audit_source``); None without a fit."""
    meta = None if result.candidates is None else result.candidates.metadata
    if result.estimate is None or not meta or "X_OhatO" not in meta:
        return None
    return result.estimate.X_WO.GetAsMatrix4() @ np.asarray(meta["X_OhatO"])


def _audit_record(grasp: AuditGrasp, result: TrialResult, split: str, wall: float) -> dict:
    """``extra["audit"]``: the grasp's key, strata and data, where it was placed and where the
    object lay when the trial found it (how far it moved and turned settling [m, deg]), the
    candidate's hand pose in world."""
    X_WH = turn = shift = X_WO_settled = None
    settled = _settled(result)
    if settled is not None:
        X_WO_settled = settled.tolist()
        R = grasp.X_WO[:3, :3].T @ settled[:3, :3]
        turn = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
        shift = float(np.linalg.norm(settled[:3, 3] - grasp.X_WO[:3, 3]))
    if result.estimate is not None and result.candidates is not None \
            and len(result.candidates.X_OH):
        X_WH = (result.estimate.X_WO.GetAsMatrix4() @ result.candidates.X_OH[0]).tolist()
    return {"key": grasp.key, "object": grasp.object, "grasp": grasp.grasp, "split": split,
            "set": grasp.set, "family": grasp.family, "class": grasp.grasp_class,
            "class_name": grasp.class_name, "approach": grasp.approach,
            "data_epsilon": grasp.epsilon, "palm_contact": grasp.palm_contact,
            "data_source": grasp.source, "view": grasp.view, "X_WO_placed": grasp.X_WO.tolist(),
            "X_WO_settled": X_WO_settled, "settle_turn_deg": turn, "settle_shift_m": shift,
            "X_OH": grasp.X_OH.tolist(), "q": grasp.q.tolist(), "X_WH": X_WH,
            "fingerprint": grasp.fingerprint, "wall_s": wall}


def audit_grasp(base, grasp: AuditGrasp, split: str, config: AuditConfig, key: str,
                hand=None, stop: StopRequest | None = None) -> TrialResult:
    """One grasp's trial (module docstring) on a fresh twin (freed after); its record carries
    the series ``key`` and ``extra["audit"]``. Nothing is logged."""
    from station.twin.runner import StationSimulation
    from trial.perception_stage import true_object_mesh
    from trial.run import run_trial
    from trial.setup import ObjectChoice, trial_context

    start = time.perf_counter()
    scenario = _scenario(base, grasp, config)
    vertices_O = np.asarray(true_object_mesh(scenario.object).vertices)
    source = DataGraspSource(grasp.X_OH, grasp.q, vertices_O, config.pregrasp_gap, hand)
    trial_config = dataclasses.replace(config.trial, oracle_perception=True)
    context = trial_context(scenario, config.scenario_name,
                            ObjectChoice(grasp.set, grasp.object, split), hand=source.hand)
    with StationSimulation(scenario) as sim:
        result = run_trial(sim, context, trial_config, stop=stop, source=source)
    record = result.record
    record.series_key, record.series_k = key, grasp.grasp
    record.extra["audit"] = _audit_record(grasp, result, split, time.perf_counter() - start)
    return result


def run_audit(base, grasps: list[AuditGrasp], split: str, config: AuditConfig,
              log: TrialLog, resume: bool = False,
              stop: StopRequest | None = None) -> Iterator[AuditOutcome]:
    """Audit ``grasps`` in order, each logged as it ends and yielded; with ``resume`` those
    the log holds for the series (same key and fingerprint) are skipped. A requested ``stop``
    ends the current trial as aborted (logged) and the audit after it."""
    from planner.hand import PlannerHand
    from station.scene_object import ObjectPlacementError

    stop = stop or StopRequest()
    key = series_key(split, config, cell_hash(base))
    done = audited(log, key) if resume else {}
    hand = None
    for grasp in grasps:
        if done.get(grasp.key) == grasp.fingerprint:
            continue
        if stop.requested:
            break
        start = time.perf_counter()
        hand = hand or PlannerHand()
        try:
            result = audit_grasp(base, grasp, split, config, key, hand, stop)
        except ObjectPlacementError as error:  # the data's pose collides in this scenario
            _log.warning("%s: not audited: %s", grasp.key, error)
            yield AuditOutcome(grasp, None, None, time.perf_counter() - start)
            continue
        trial_id = log.append(result.record)
        yield AuditOutcome(grasp, trial_id, result, time.perf_counter() - start)


def cell_hash(base) -> str:
    """The scenario's hash without its object (each grasp places its own)."""
    from pydrake.common.yaml import yaml_dump_typed

    from trial.log_io import scenario_hash

    return scenario_hash(yaml_dump_typed(dataclasses.replace(base, object=None)))
