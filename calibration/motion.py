"""Moving the arm between calibration poses the way every motion of this stack is made: a
collision-checked path from the last command to the target (``motion``, the held
board included in the robot's geometry), timed within Franka's limits and verified at 1 kHz,
then streamed to ``panda.position`` (``station.streaming``). Nothing moves when planning fails.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from motion import MotionPlanConfig, PlanningModel, plan_joint_motion
from station.protocols import StationRunner
from station.streaming import CommandStream

__all__ = ["CalibrationMoveResult", "PlannedMover", "PlannedMoverConfig"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PlannedMoverConfig:
    settle_time: float = 0.3
    """[s] held at the end of each move before the tracking check."""
    tracking_tolerance: float = 0.02
    """[rad] largest joint error after settling that counts as arrived."""
    plan: MotionPlanConfig = field(default_factory=MotionPlanConfig)


@dataclass(frozen=True)
class CalibrationMoveResult:
    success: bool
    status: str
    """``arrived``, ``plan: <why>`` (nothing was sent) or ``tracking_error (...)``."""
    duration: float = 0.0
    """[s] of planned arm motion."""


class PlannedMover:
    """``move_to(q)`` for :func:`calibration.collect.collect_hand_eye_samples`: plan, check,
    stream. ``stream`` (default: a new one on ``runner``) keeps every command sent."""

    def __init__(self, runner: StationRunner, model: PlanningModel,
                 stream: CommandStream | None = None,
                 config: PlannedMoverConfig = PlannedMoverConfig()):
        self.runner, self.model, self.config = runner, model, config
        self.stream = stream or CommandStream(runner)

    def __call__(self, q_goal) -> CalibrationMoveResult:
        q_hand = np.asarray(self.runner.hand_state().grasp_q, dtype=float)
        plan = plan_joint_motion(self.model, self.stream.position, np.asarray(q_goal, float),
                                 q_hand, self.config.plan)
        if not plan.success:
            _log.warning("no motion to the calibration pose: %s", plan.status)
            return CalibrationMoveResult(False, f"plan: {plan.status}")
        (motion,) = plan.motions
        outcome = self.stream.follow(motion.trajectory, self.config.settle_time,
                                     self.config.tracking_tolerance)
        return CalibrationMoveResult(outcome.success, outcome.status, motion.trajectory.duration)
