"""One planned arm move to a named or given joint position, as the lab does it every day
(``apps/move_arm.py``): planned from the *measured* position with the cell's collision model,
timed within Franka's limits and checked at 1 kHz (``motion.plan_joint_motion``), then
streamed (``station.streaming.CommandStream``) to whatever ``StationRunner`` drives the arm, the
twin or the real Panda. Nothing is sent unless the plan succeeded."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from cell.panda import PANDA_JOINTS, PANDA_READY_Q
from trial.errors import TrialError
from trial.stop import StopRequest, stream_stop

__all__ = ["NAMED_POSES", "MoveResult", "move_arm", "parse_target"]

_log = logging.getLogger(__name__)

NAMED_POSES: dict[str, tuple[float, ...]] = {"ready": PANDA_READY_Q, "home": PANDA_READY_Q}
"""``home`` is the ready pose (``cell.panda``: every trial starts and ends there)."""


@dataclass
class MoveResult:
    success: bool
    status: str
    """``arrived``, ``already there``, the planner's failure, the stream's tracking error, or
    ``stopped`` (a stop ended the move; the arm holds where it came to rest)."""
    q_start: np.ndarray
    q_goal: np.ndarray
    duration: float = 0.0
    """[s] of the timed motion."""
    timings: dict[str, float] = field(default_factory=dict)


def parse_target(text: list[str]) -> np.ndarray:
    """``["ready"]``, ``["home"]`` or seven numbers [rad]; TrialError otherwise."""
    if len(text) == 1 and text[0] in NAMED_POSES:
        return np.array(NAMED_POSES[text[0]], dtype=float)
    try:
        q = np.array([float(v) for v in text])
    except ValueError:
        q = np.zeros(0)
    if q.shape != (len(PANDA_JOINTS),) or not np.all(np.isfinite(q)):
        raise TrialError(f"--to takes {' | '.join(NAMED_POSES)} or {len(PANDA_JOINTS)} joint "
                         f"positions [rad], got {' '.join(text)}")
    return q


def move_arm(runner, scenario, q_goal, q_hand=None, settle_time: float = 0.3,
             tolerance: float = 0.01, already: float = 1e-3,
             stop: StopRequest | None = None) -> MoveResult:
    """Plan and stream one move of the arm to ``q_goal`` [rad]; ``q_hand`` the hand's grasp
    vector the planner assumes (None: the hand's measured posture, open if it has none).
    ``stop`` (``trial.stop``): a stop requested while the move streams decelerates the arm
    to rest along the planned path, where it holds (status ``stopped``, not a success)."""
    from motion import PlanningModel, plan_joint_motion
    from station.streaming import CommandStream

    q_goal = np.asarray(q_goal, dtype=float)
    q_start = np.asarray(runner.panda_q(), dtype=float)
    if np.abs(q_goal - q_start).max() <= already:
        return MoveResult(True, "already there", q_start, q_goal)
    if q_hand is None:
        try:
            q_hand = np.asarray(runner.hand_state().grasp_q)
        except Exception as error:  # no hand connected: plan with the hand open
            _log.info("planning with the hand open (%s)", error)
            q_hand = np.zeros(7)
    start = time.perf_counter()
    model = PlanningModel.for_scenario(scenario)
    plan = plan_joint_motion(model, q_start, q_goal, q_hand)
    timings = {"plan": time.perf_counter() - start}
    if not plan.success:
        return MoveResult(False, f"not planned: {plan.status}; nothing moved", q_start, q_goal,
                          timings=timings)
    motion = plan.motions[0]
    stream = CommandStream(runner)
    start = time.perf_counter()
    follow = stream.follow(motion.trajectory, settle_time, tolerance, stream_stop(stop))
    timings["move"] = time.perf_counter() - start
    return MoveResult(follow.success, follow.status, q_start, q_goal,
                      motion.trajectory.duration, timings)
