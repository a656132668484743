"""The close-lift-rotate part of the real-robot protocol with the hand already around the object
(``apps/station_demo.py``, ``benchmarks/bench_station.py``): close until stall, lift along world
+z, rotate joint 7 by each of ``angles``. Every arm motion is planned by ``motion``
(collision-checked Cartesian line or joint edge, Toppra-timed, verified at 1 kHz against
Franka's limits) from the last command and streamed by ``station.streaming``; a motion that
does not plan is not sent and ends the sequence.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from motion import MotionPlanConfig, PlanningModel, plan_joint_motion, plan_line_motion
from station.hand_primitives import hand_close_until_stall
from station.protocols import StationRunner
from station.streaming import CommandStream
from trial.execute import ExecutionResult
from trial.judge import GRIP_PHASE, Judge

__all__ = ["SequenceConfig", "StepResult", "close_lift_rotate", "lift_hand", "rotate_joint7"]


@dataclass(frozen=True)
class SequenceConfig:
    lift: float = 0.15
    """[m] along world +z after closing."""
    angles: tuple[float, ...] = (np.pi / 2, -np.pi / 2, -np.pi / 2, np.pi / 2)
    """[rad] successive relative rotations of joint 7 (+90, back, -90, back)."""
    rotation_names: tuple[str, ...] = ("rotate_plus", "rotate_back", "rotate_minus",
                                       "rotate_home")
    """Phase name of each rotation (the trial's names)."""
    settle_time: float = 0.3
    """[s] held after each arm motion before the tracking check."""
    tracking_tolerance: float = 0.05
    """[rad] largest joint error after settling that counts as arrived (the payload pulls)."""
    plan: MotionPlanConfig = field(default_factory=MotionPlanConfig)


@dataclass(frozen=True)
class StepResult:
    """One arm motion: ``status`` ``arrived``, ``plan: <why>`` (nothing sent) or
    ``tracking_error (...)``; ``tracking_error`` [rad] after settling (None: not streamed)."""

    success: bool
    status: str
    tracking_error: float | None = None


def _stream(stream: CommandStream, plan, config: SequenceConfig) -> StepResult:
    if not plan.success:
        return StepResult(False, f"plan: {plan.status}")
    (motion,) = plan.motions
    outcome = stream.follow(motion.trajectory, config.settle_time, config.tracking_tolerance)
    return StepResult(outcome.success, outcome.status, outcome.tracking_error)


def lift_hand(runner: StationRunner, model: PlanningModel, stream: CommandStream,
              config: SequenceConfig) -> StepResult:
    """Plan, check and stream a straight lift of the hand by ``config.lift`` [m] along world
    +z from the last command, with the hand's current posture (hand-object pairs not
    checked)."""
    q = stream.position
    q_hand = np.asarray(runner.hand_state().grasp_q)
    X_WH = model.hand_pose(q)
    X_end = RigidTransform(X_WH.rotation(), X_WH.translation() + [0.0, 0.0, config.lift])
    return _stream(stream, plan_line_motion(model, q, X_end, q_hand, True, config.plan), config)


def rotate_joint7(runner: StationRunner, model: PlanningModel, stream: CommandStream,
                  angle: float, config: SequenceConfig) -> StepResult:
    """Plan, check and stream a rotation of joint 7 by ``angle`` [rad] from the last command."""
    q = stream.position
    goal = q.copy()
    goal[6] += angle
    q_hand = np.asarray(runner.hand_state().grasp_q)
    return _stream(stream, plan_joint_motion(model, q, goal, q_hand, config.plan), config)


def close_lift_rotate(runner: StationRunner, model: PlanningModel,
                      stream: CommandStream | None = None,
                      config: SequenceConfig = SequenceConfig(),
                      judge: Judge | None = None) -> ExecutionResult:
    """Close until stall, lift by ``config.lift``, rotate joint 7 by each of ``config.angles``;
    stops at the first failing phase (the result's ``status`` is ``ok`` or ``<phase>:
    <reason>``). ``model``: the planning model of the cell (the held
    object is not in it; hand-object pairs are not checked); ``stream`` default: a new one;
    ``judge`` observes the object after closing and after every arm phase."""
    start, wall = runner.time, time.perf_counter()
    stream = stream or CommandStream(runner)
    result = ExecutionResult(True, "ok")
    steps = [("close", lambda: hand_close_until_stall(runner)),
             ("lift", lambda: lift_hand(runner, model, stream, config))]
    steps += [(name, lambda a=a: rotate_joint7(runner, model, stream, a, config))
              for name, a in zip(config.rotation_names, config.angles, strict=True)]
    for name, step in steps:
        outcome = step()
        result.phases[name] = outcome.success
        if getattr(outcome, "tracking_error", None) is not None:
            result.tracking_error[name] = outcome.tracking_error
        if not outcome.success:
            result.success, result.status = False, f"{name}: {outcome.status}"
            break
        if judge is not None:
            judge.observe(name if name != "close" else GRIP_PHASE)
    result.sim_time = runner.time - start
    result.wall_time = time.perf_counter() - wall
    return result
