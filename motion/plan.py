"""The arm motion of one grasp trial, planned before anything moves.

For a ranked list of grasps (X_OH, pre-grasp hand posture, closed hand posture) on an object at
``X_WO``, take the first one whose every phase plans. All candidates are first screened in rank
order by kinematics alone (reach radius, then IK of the grasp and pre-grasp poses without
collision constraints, which takes milliseconds); the survivors, in rank order, are planned in
full with the screen's solutions as IK seeds, each pre-shape only if the hand itself is clear of
the scene at the screen's solutions (the hand's pose and posture fix where all its bodies are,
so no arm configuration could clear a hand collision):

1. ``pregrasp``: IK of the pre-grasp pose (the grasp pose backed off along the hand's approach
   axis +z_H by ``pregrasp_distance``) with the hand pre-shaped (the source's posture opened by
   each of ``preshape_openings`` in turn), then a collision-checked RRT-Connect path from the start
   configuration (object and table obstacles, hand included; the hand keeps the free-motion
   clearance ``hand_object_clearance`` from the object, as the pre-grasp pose must).
2. ``approach``: IK of the grasp pose, then the straight Cartesian line pre-grasp -> grasp,
   checked with the pre-shaped hand against the object's hull too (hand-object padding of
   ``PlanningModelConfig``: touching within a tolerance is allowed at the grasp).
3. ``lift``: straight line up by ``lift_height`` with the hand at the closed posture.
4. ``return``: collision-checked path back to the start configuration.
5. ``rotate``: joint 7 by +angle, back, by -angle, back (each edge checked).

After the approach the collision model keeps the pre-shaped hand with hand-object pairs
filtered: the closing fingers move inwards, within the pre-shape's envelope around the object
(the estimated closed posture, found without the table, would reach into it for low objects);
the held object itself is not modelled.

Every phase is timed with ``motion.timing`` (Toppra, jerk-bounded, verified at 1 kHz
against Franka's limits). Nothing here commands the robot.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from motion.errors import MotionInputError
from motion.ik import (
    IkConfig,
    hand_pose_collides,
    hand_pose_reachable,
    solve_cartesian_line,
    solve_hand_ik,
)
from motion.model import ArmCollisionChecker, PlanningModel, hand_q8, preshape
from motion.path_planner import STOPPED, PathPlannerConfig, plan_joint_path
from motion.timing import TimingConfig, time_joint_path
from motion.trajectory import TimedTrajectory

__all__ = ["GraspCandidate", "MotionPlanConfig", "PHASES", "PlanResult", "PlannedPhase",
           "plan_grasp_motion", "plan_joint_motion", "plan_line_motion"]

LOGGER = logging.getLogger(__name__)
PHASES = ("pregrasp", "approach", "lift", "return", "rotate")


@dataclass(frozen=True)
class MotionPlanConfig:
    pregrasp_distance: float = 0.10
    """[m] back-off of the pre-grasp pose along -z_H."""
    lift_height: float = 0.15
    """[m] straight lift along world +z after closing."""
    rotate_angle: float = np.pi / 2
    """[rad] joint-7 rotation each way at the start configuration."""
    max_candidates: int = 20
    """Most candidates planned in full (after the screen), in rank order."""
    screen_candidates: int = 100
    """Most candidates screened by kinematics alone, in rank order."""
    screen: bool = True
    """False: no kinematic screen (only the reach radius), full IK seeded at the start
    configuration for every candidate (the slower behaviour, for comparison)."""
    reach_radius: float = 1.0
    """[m] a hand pose farther than this from the shoulder (joint 2's axis) fails without IK
    (the Panda reaches 0.855 m from it; the adapter and palm add about 0.1 m)."""
    preshape_openings: tuple[float, ...] = (0.5, 0.25, 0.0)
    """[rad] the proximal joints are opened by this from the source's posture before the
    approach (the paper's small gap, closed by close-until-stall); tried in order per candidate
    (a wide pre-shape reaches into the table in top grasps of low objects)."""
    ik: IkConfig = IkConfig()
    path: PathPlannerConfig = PathPlannerConfig()
    timing: TimingConfig = TimingConfig()


@dataclass(frozen=True)
class GraspCandidate:
    X_OH: np.ndarray
    """(4, 4) hand pose in the object frame."""
    q_pregrasp: np.ndarray
    """(7,) [rad] the source's hand posture at the grasp pose (opened by
    ``preshape_opening`` for transit and approach)."""
    q_grasp: np.ndarray
    """(7,) [rad] hand posture after closing on the estimate (recorded; not in the collision
    model, see the module docstring)."""


@dataclass
class PlannedPhase:
    name: str
    """``pregrasp``, ``approach``, ``lift``, ``return``, ``rotate_plus``, ``rotate_back``,
    ``rotate_minus``, ``rotate_home``."""
    waypoints: np.ndarray
    trajectory: TimedTrajectory


@dataclass
class PlanResult:
    success: bool
    status: str
    """``ok``, ``no_candidates``, ``no_reachable_grasp (...)``, ``stopped`` (its
    ``should_stop``), or a single motion's failure."""
    phases: dict[str, bool] = field(default_factory=dict)
    """Per PHASES entry, of the chosen (or last tried) candidate."""
    chosen_index: int | None = None
    """Index into the candidate list given (not the rank)."""
    motions: list[PlannedPhase] = field(default_factory=list)
    attempts: list[dict] = field(default_factory=list)
    """Per candidate tried: index and the failing phase with its reason."""
    X_WH_grasp: RigidTransform | None = None
    X_WH_pregrasp: RigidTransform | None = None
    timings: dict[str, float] = field(default_factory=dict)
    """[s] wall: ik, paths, timing, total."""
    q_preshape: np.ndarray | None = None
    """(7,) [rad] the chosen hand pre-shape (grasp vector) of transit and approach."""

    @property
    def duration(self) -> float:
        """[s] of arm motion (hand motions not included)."""
        return float(sum(m.trajectory.duration for m in self.motions))


class _PhaseFailed(Exception):
    def __init__(self, phase: str, reason: str):
        super().__init__(f"{phase}: {reason}")
        self.phase, self.reason = phase, reason


class _Timer:
    """The phases' time totals, and the caller's ``should_stop`` that IK and path searches
    read (``should_stop``: None, or the caller's, remembered once it said stop)."""

    def __init__(self, should_stop: Callable[[], bool] | None = None):
        self.totals: dict[str, float] = {"screen": 0.0, "ik": 0.0, "paths": 0.0,
                                         "timing": 0.0}
        self._caller, self._said = should_stop, False
        self.should_stop = None if should_stop is None else self._read

    def _read(self) -> bool:
        self._said = self._said or bool(self._caller())
        return self._said

    @property
    def stopped(self) -> bool:
        return self._said or (self.should_stop is not None and self._read())

    def add(self, key: str, start: float) -> None:
        self.totals[key] += time.perf_counter() - start


def _timed(name, waypoints, kind, config, timer) -> PlannedPhase:
    start = time.perf_counter()
    result = time_joint_path(np.asarray(waypoints), config.timing, kind=kind)
    timer.add("timing", start)
    if not result.success:
        raise _PhaseFailed(name, f"timing failed: {result.status}")
    return PlannedPhase(name, np.asarray(waypoints), result.trajectory)


def _path(name, checker, qa, qb, config, timer) -> np.ndarray:
    start = time.perf_counter()
    result = plan_joint_path(checker, qa, qb, config.path, timer.should_stop)
    timer.add("paths", start)
    if not result.success:
        raise _PhaseFailed(name, f"path: {result.status}")
    return result.waypoints


def _line(name, model, q_from, X_to, hand8, config, timer, check_hand_object,
          touch: bool = False) -> np.ndarray:
    start = time.perf_counter()
    result = solve_cartesian_line(model, q_from, X_to, hand8, True, config.ik,
                                  check_hand_object, hand_object_touch=touch,
                                  should_stop=timer.should_stop)
    timer.add("ik", start)
    if not result.success:
        raise _PhaseFailed(name, f"cartesian line: {result.status}")
    return result.waypoints


def _ik(name, model, X_WH, q_seed, hand8, allowed, config, timer, checker=None,
        q_nominal=None):
    start = time.perf_counter()
    result = solve_hand_ik(model, X_WH, q_seed, hand8, allowed, config.ik,
                           q_nominal=q_seed if q_nominal is None else q_nominal,
                           checker=checker, should_stop=timer.should_stop)
    timer.add("ik", start)
    if not result.success:
        detail = f" ({result.detail})" if result.detail else ""
        raise _PhaseFailed(name, f"ik: {result.status}{detail}")
    return result.q


def _hand_poses(X_WO, cand: GraspCandidate, config) -> tuple[RigidTransform, RigidTransform]:
    X_WH = X_WO @ RigidTransform(np.asarray(cand.X_OH, dtype=float))
    return X_WH, X_WH @ RigidTransform([0.0, 0.0, -config.pregrasp_distance])


def _screen(model, q_start, X_WO, cand: GraspCandidate, config, timer
            ) -> tuple[np.ndarray, np.ndarray | None]:
    """The arm positions reaching the grasp and pre-grasp poses by kinematics alone (the
    pre-grasp's is None without the screen), or _PhaseFailed."""
    start = time.perf_counter()
    try:
        X_WH, X_WP = _hand_poses(X_WO, cand, config)
        for name, X in (("approach", X_WH), ("pregrasp", X_WP)):
            distance = float(np.linalg.norm(X.translation() - model.shoulder))
            if distance > config.reach_radius:
                raise _PhaseFailed(name, f"out_of_reach ({distance:.2f} m from the shoulder > "
                                         f"{config.reach_radius} m)")
        if not config.screen:
            return q_start, None
        hand8 = hand_q8(cand.q_pregrasp)  # the palm frame does not depend on the fingers
        grasp = hand_pose_reachable(model, X_WH, q_start, hand8, config.ik)
        if not grasp.success:
            raise _PhaseFailed("approach", "ik: unreachable (kinematics alone)")
        pre = hand_pose_reachable(model, X_WP, grasp.q, hand8, config.ik)
        if not pre.success:
            raise _PhaseFailed("pregrasp", "ik: unreachable (kinematics alone)")
        return grasp.q, pre.q
    finally:
        timer.add("screen", start)


def _hand_blocked(model, cand: GraspCandidate, opening, q_grasp, q_pre, timer
                  ) -> _PhaseFailed | None:
    """Whether the pre-shaped hand itself collides with the scene at the grasp pose (object
    contact allowed, as in the approach) or at the pre-grasp pose (not allowed), judged at the
    screen's kinematic solutions. The hand's pose and posture fix where all its bodies are, so
    no arm configuration can clear such a collision and the pre-shape is skipped without IK."""
    start = time.perf_counter()
    try:
        pre8 = hand_q8(preshape(cand.q_pregrasp, opening))
        for phase, q_arm, allowed in (("approach", q_grasp, True), ("pregrasp", q_pre, False)):
            checker = ArmCollisionChecker(model, pre8, allowed)
            if not checker.config_free(q_arm) and hand_pose_collides(model, checker, q_arm):
                pairs = ", ".join(f"{a}-{b}" for a, b in checker.colliding_pairs(q_arm)[:4])
                return _PhaseFailed(phase, f"ik: hand pose in collision ({pairs})")
        return None
    finally:
        timer.add("screen", start)


def _plan_candidate(model, q_start, X_WO, cand: GraspCandidate, opening, config, timer, phases,
                    q_seed):
    pre8 = hand_q8(preshape(cand.q_pregrasp, opening))
    X_WH, X_WP = _hand_poses(X_WO, cand, config)
    touching = ArmCollisionChecker(model, pre8, hand_object_touch=True)  # at the grasp pose
    q_grasp = _ik("approach", model, X_WH, q_seed, pre8, True, config, timer, touching,
                  q_nominal=q_start)
    q_pre = _ik("pregrasp", model, X_WP, q_grasp, pre8, False, config, timer)
    clear = ArmCollisionChecker(model, pre8)  # a free motion keeps clear of the object
    transit = _path("pregrasp", clear, q_start, q_pre, config, timer)
    motions = [_timed("pregrasp", transit, "polyline", config, timer)]
    phases["pregrasp"] = True
    approach = _line("approach", model, q_pre, X_WH, pre8, config, timer, True, touch=True)
    motions.append(_timed("approach", approach, "smooth", config, timer))
    phases["approach"] = True
    X_lift = RigidTransform(X_WH.rotation(), X_WH.translation() + [0, 0, config.lift_height])
    lift = _line("lift", model, approach[-1], X_lift, pre8, config, timer, False)
    motions.append(_timed("lift", lift, "smooth", config, timer))
    phases["lift"] = True
    held = ArmCollisionChecker(model, pre8, hand_object_allowed=True)
    back = _path("return", held, lift[-1], q_start, config, timer)
    motions.append(_timed("return", back, "polyline", config, timer))
    phases["return"] = True
    motions.extend(_rotations(held, q_start, config, timer))
    phases["rotate"] = True
    return motions, X_WH, X_WP


def _rotations(checker, q_home, config, timer) -> list[PlannedPhase]:
    plus, minus = q_home.copy(), q_home.copy()
    plus[6] += config.rotate_angle
    minus[6] -= config.rotate_angle
    out = []
    legs = [("rotate_plus", q_home, plus), ("rotate_back", plus, q_home),
            ("rotate_minus", q_home, minus), ("rotate_home", minus, q_home)]
    for name, qa, qb in legs:
        if np.any(qb < checker.q_min) or np.any(qb > checker.q_max):
            raise _PhaseFailed("rotate", f"{name}: joint 7 target {qb[6]:.3f} rad outside "
                                         f"[{checker.q_min[6]:.3f}, {checker.q_max[6]:.3f}]")
        if not checker.edge_free(qa, qb):
            raise _PhaseFailed("rotate", f"{name}: edge in collision")
        out.append(_timed("rotate", np.array([qa, qb]), "polyline", config, timer))
        out[-1].name = name
    return out


def _plan_preshapes(model, q_start, X_WO, candidates, index, config, timer,
                    result: PlanResult, q_seed, q_pre_seed) -> PlanResult:
    """Candidate ``index`` planned in full with each pre-shape in turn: the plan of the first
    that plans, else ``result`` with the failed attempts added; status ``stopped`` when the
    stop was requested before or during one (that attempt is not recorded)."""
    for opening in config.preshape_openings:
        if timer.stopped:
            return PlanResult(False, STOPPED, attempts=result.attempts)
        phases = dict.fromkeys(PHASES, False)
        blocked = None if q_pre_seed is None else _hand_blocked(
            model, candidates[index], opening, q_seed, q_pre_seed, timer)
        if blocked is not None:
            result.attempts.append({"index": index, "opening": opening,
                                    "phase": blocked.phase, "reason": blocked.reason})
            result.phases = phases
            continue
        try:
            motions, X_WH, X_WP = _plan_candidate(model, q_start, X_WO, candidates[index],
                                                  opening, config, timer, phases, q_seed)
        except _PhaseFailed as failure:
            if timer.stopped:
                return PlanResult(False, STOPPED, attempts=result.attempts)
            result.attempts.append({"index": index, "opening": opening,
                                    "phase": failure.phase, "reason": failure.reason})
            result.phases = phases
            LOGGER.info("candidate %d, opening %.2f rad: %s failed (%s)", index, opening,
                        failure.phase, failure.reason)
            continue
        return PlanResult(True, "ok", phases, index, motions, result.attempts, X_WH, X_WP,
                          q_preshape=preshape(candidates[index].q_pregrasp, opening))
    return result


def _check_start(model: PlanningModel, q_start) -> np.ndarray:
    q = np.asarray(q_start, dtype=float)
    if q.shape != (7,) or not np.all(np.isfinite(q)):
        raise MotionInputError(f"q_start must be 7 finite arm positions [rad], got {q}")
    return q


def plan_grasp_motion(model: PlanningModel, q_start, X_WO: RigidTransform,
                      candidates: list[GraspCandidate], order=None,
                      config: MotionPlanConfig = MotionPlanConfig(),
                      should_stop: Callable[[], bool] | None = None) -> PlanResult:
    """Plan the trial's arm motion for the first reachable candidate in ``order`` (indices
    into ``candidates``; default: as given). Returns a :class:`PlanResult`; a failure commands
    nothing and says, per candidate tried, which phase failed and why. ``should_stop`` is read
    between candidates and pre-shapes, by every IK solve (``solve_hand_ik``, inside the solver
    too) and by every path search (``plan_joint_path``): when it returns True planning ends
    with status ``"stopped"``."""
    start = time.perf_counter()
    q_start = _check_start(model, q_start)
    order = list(range(len(candidates))) if order is None else [int(i) for i in order]
    timer = _Timer(should_stop)
    result = PlanResult(False, "no_candidates")
    planned = 0
    for index in order[:config.screen_candidates]:
        if planned >= config.max_candidates:
            break
        if timer.stopped:
            result = PlanResult(False, STOPPED, attempts=result.attempts)
            break
        try:
            q_seed, q_pre_seed = _screen(model, q_start, X_WO, candidates[index], config, timer)
        except _PhaseFailed as failure:
            result.attempts.append({"index": index, "opening": None, "phase": failure.phase,
                                    "reason": failure.reason})
            result.phases = dict.fromkeys(PHASES, False)
            continue
        planned += 1
        result = _plan_preshapes(model, q_start, X_WO, candidates, index, config, timer, result,
                                 q_seed, q_pre_seed)
        if result.success or result.status == STOPPED:
            break
    if not result.success and result.attempts and result.status != STOPPED:
        counts: dict[str, int] = {}
        for attempt in result.attempts:
            counts[attempt["phase"]] = counts.get(attempt["phase"], 0) + 1
        summary = ", ".join(f"{k} {v}" for k, v in counts.items())
        tried = len({a["index"] for a in result.attempts})
        screened = sum(a["opening"] is None for a in result.attempts)
        result.status = (f"no_reachable_grasp ({tried} tried, {screened} screened out by "
                         f"kinematics, {len(result.attempts) - screened} pre-shapes planned; "
                         f"failed at {summary})")
    result.timings = {**timer.totals, "total": time.perf_counter() - start}
    return result


def plan_joint_motion(model: PlanningModel, q_start, q_goal, q_hand=np.zeros(7),
                      config: MotionPlanConfig = MotionPlanConfig()) -> PlanResult:
    """A single collision-checked, timed move ``q_start`` -> ``q_goal`` [rad] with the hand at
    ``q_hand`` (grasp vector). Failure statuses are the path planner's (``goal_in_collision``,
    ``goal_out_of_limits``, ``no_path``, ...) or the timing's; nothing is commanded."""
    start = time.perf_counter()
    q_start = _check_start(model, q_start)
    timer = _Timer()
    try:
        checker = ArmCollisionChecker(model, hand_q8(q_hand))
        path = _path("move", checker, q_start, q_goal, config, timer)
        motion = _timed("move", path, "polyline", config, timer)
    except _PhaseFailed as failure:
        return PlanResult(False, failure.reason.removeprefix("path: "),
                          timings={**timer.totals, "total": time.perf_counter() - start})
    return PlanResult(True, "ok", motions=[motion],
                      timings={**timer.totals, "total": time.perf_counter() - start})


def plan_line_motion(model: PlanningModel, q_start, X_WH_end: RigidTransform,
                     q_hand=np.zeros(7), hand_object_allowed: bool = True,
                     config: MotionPlanConfig = MotionPlanConfig()) -> PlanResult:
    """A single timed move of the hand along the straight line from its pose at ``q_start``
    [rad] to ``X_WH_end`` (e.g. a lift), with the hand at ``q_hand`` (grasp vector); every
    waypoint and edge collision-checked (hand-object pairs left out when
    ``hand_object_allowed``). Nothing is commanded."""
    start = time.perf_counter()
    q_start = _check_start(model, q_start)
    timer = _Timer()
    try:
        line = _line("line", model, q_start, X_WH_end, hand_q8(q_hand), config, timer,
                     not hand_object_allowed)
        motion = _timed("line", line, "smooth", config, timer)
    except _PhaseFailed as failure:
        return PlanResult(False, failure.reason,
                          timings={**timer.totals, "total": time.perf_counter() - start})
    return PlanResult(True, "ok", motions=[motion],
                      timings={**timer.totals, "total": time.perf_counter() - start})
