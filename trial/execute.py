"""Execution of a planned grasp on the station, through its ports only: pre-shape the hand,
stream the arm's trajectories to ``panda.position`` at 1 kHz (``station.streaming``), close
until stall, lift, return, rotate."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from motion.plan import PlannedPhase, PlanResult
from station.hand_primitives import hand_close_until_stall, hand_move_to
from station.protocols import StationRunner
from station.streaming import CommandStream
from trial.judge import GRIP_PHASE, JUDGED_PHASES, Judge
from trial.stop import StopRequest, stream_stop

__all__ = ["ExecutionConfig", "ExecutionResult", "execute_plan"]

LOGGER = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExecutionConfig:
    period: float = 1e-3
    """[s] between streamed commands (libfranka's 1 kHz)."""
    settle_time: float = 0.3
    """[s] held after each arm motion before the tracking check."""
    tracking_tolerance: float = 0.05
    """[rad] largest joint error after settling that counts as arrived (contact with the
    object during approach and the payload afterwards pull the arm off its command)."""


@dataclass
class ExecutionResult:
    success: bool
    status: str
    """``ok`` or ``<phase>: <reason>``."""
    phases: dict[str, bool] = field(default_factory=dict)
    sim_time: float = 0.0
    wall_time: float = 0.0
    tracking_error: dict[str, float] = field(default_factory=dict)
    """[rad] per arm motion after settling."""


def _arm(stream: CommandStream, motion: PlannedPhase, config: ExecutionConfig,
         result: ExecutionResult, stop: StopRequest | None) -> bool:
    outcome = stream.follow(motion.trajectory, config.settle_time, config.tracking_tolerance,
                            stream_stop(stop))
    result.tracking_error[motion.name] = outcome.tracking_error
    if outcome.stopped:  # at rest on the phase's path, held: the trial ends here
        stop.check(f"during execution phase {motion.name}")
    if not outcome.success:
        result.status = f"{motion.name}: {outcome.status}"
    return outcome.success


def _flags(values) -> str:
    return "".join("1" if v else "0" for v in values)


def execute_plan(sim: StationRunner, stream: CommandStream, plan: PlanResult, q_preshape,
                 config: ExecutionConfig = ExecutionConfig(),
                 judge: Judge | None = None, stop: StopRequest | None = None,
                 q_arrival=None) -> ExecutionResult:
    """Run ``plan`` (a successful plan) with the hand pre-shaped to
    ``q_preshape`` (grasp vector [rad]; the fingers' motors go to the proximal angles); stops
    at the first failing phase. ``judge`` observes the object after closing and at the end of
    each judged phase (the motion goes on through every phase whatever it sees). ``stop``
    is checked before each phase and while a phase moves: a requested stop raises
    ``TrialAborted``, before the next phase, during a hand motion once its motors are told to
    hold where they are (``station.hand_primitives``), or during an arm motion once the arm has
    decelerated to rest along the phase's path (``station.streaming``, ``motion.stopping``);
    the arm then holds there.
    ``q_arrival`` (grasp vector [rad], or None): at the grasp pose the fingers move to it
    (phase ``arrive``) before the close, which then starts there."""
    start, wall = sim.time, time.perf_counter()
    result = ExecutionResult(False, "")
    motions = {m.name: m for m in plan.motions}
    q = np.asarray(q_preshape, dtype=float)
    halt = None if stop is None else (lambda: stop.requested)  # the hand's motors then hold
    steps = [("preshape", lambda: hand_move_to(sim, [q[0], q[1], q[2], q[3]],
                                               should_stop=halt))]
    steps += [(name, motions[name]) for name in ("pregrasp", "approach")]
    if q_arrival is not None:
        a = np.asarray(q_arrival, dtype=float)
        steps += [("arrive", lambda: hand_move_to(sim, [a[0], a[1], a[2], a[3]],
                                                  should_stop=halt))]
    steps += [("close", lambda: hand_close_until_stall(sim, should_stop=halt))]
    steps += [(name, motions[name]) for name in ("lift", "return")]
    steps += [(m.name, m) for m in plan.motions if m.name.startswith("rotate")]
    for name, step in steps:
        if stop is not None:
            stop.check(f"before execution phase {name}")
        if callable(step):
            outcome = step()
            if outcome.status == "stopped":  # the hand's motors hold where they are
                stop.check(f"during execution phase {name}")
            ok = outcome.success
            if not ok:
                st = outcome.state
                result.status = (f"{name}: {outcome.status} (done {_flags(st.done)}, stalled "
                                 f"{_flags(st.stalled)}, breakaway {_flags(st.breakaway)}, "
                                 f"q {np.round(st.grasp_q, 2).tolist()})")
        else:
            LOGGER.info("execution phase %s: streaming %.2f s of arm motion", name,
                        step.trajectory.duration)
            ok = _arm(stream, step, config, result, stop)
        result.phases[name] = ok
        if not ok:
            break
        if judge is not None and name in (GRIP_PHASE, *JUDGED_PHASES):
            judge.observe(name)
    else:
        result.success, result.status = True, "ok"
    result.sim_time, result.wall_time = sim.time - start, time.perf_counter() - wall
    return result
