"""Hand primitives acting only through ``hand.command`` and ``hand.state``: open, close until
stall, move to. Each returns a :class:`HandResult` (no exceptions for a failed motion).

Each takes an optional ``should_stop`` (a plain callable, e.g. a signal's flag) read every
``check_period`` while the motors move: when it returns True every motor is commanded to
``HandMode.STOP`` (it holds where it is) and the result is ``stopped``."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from station.ports import HandMode, HandState, hand_command
from station.protocols import StationRunner

__all__ = ["HandPrimitiveConfig", "HandResult", "hand_close_until_stall", "hand_move_to",
           "hand_open"]


@dataclass(frozen=True)
class HandPrimitiveConfig:
    timeout: float = 4.0
    """[s] simulated time before a motion counts as failed."""
    check_period: float = 0.01
    """[s] between reads of ``hand.state``."""
    settle_time: float = 0.05
    """[s] simulated after every motor reports done."""


@dataclass(frozen=True)
class HandResult:
    success: bool
    status: str
    """``done``, ``timeout`` or ``stopped`` (``should_stop``; the motors hold)."""
    state: HandState
    duration: float
    """[s] simulated."""
    wall_time: float
    """[s]."""


def _run(sim: StationRunner, command, config: HandPrimitiveConfig,
         should_stop: Callable[[], bool] | None = None) -> HandResult:
    start, wall = sim.time, time.perf_counter()
    stop = should_stop or (lambda: False)
    if stop():
        return HandResult(False, "stopped", sim.hand_state(), 0.0, time.perf_counter() - wall)
    sim.command_hand(command)
    sim.advance(config.check_period)  # let the driver see the new command
    finished = sim.advance_until(lambda: all(sim.hand_state().done) or stop(), config.timeout,
                                 config.check_period)
    if stop():
        sim.command_hand(hand_command(HandMode.STOP))
        sim.advance(config.check_period)  # let the driver see the hold
        status, finished = "stopped", False
    elif finished:
        sim.advance(config.settle_time)
        status = "done"
    else:
        status = "timeout"
    return HandResult(finished, status, sim.hand_state(), sim.time - start,
                      time.perf_counter() - wall)


def hand_open(sim: StationRunner, config: HandPrimitiveConfig = HandPrimitiveConfig(),
              should_stop: Callable[[], bool] | None = None) -> HandResult:
    """Open all fingers to 0 rad (spread held)."""
    return _run(sim, hand_command(HandMode.OPEN), config, should_stop)


def hand_close_until_stall(sim: StationRunner, spread: float | None = None,
                           config: HandPrimitiveConfig = HandPrimitiveConfig(),
                           fingers: tuple[int, ...] = (1, 2, 3),
                           should_stop: Callable[[], bool] | None = None) -> HandResult:
    """Close ``fingers`` (1..3; default all) until each stalls or reaches its limit, the others
    held (spread held, or moved to ``spread`` [rad] at the same time)."""
    modes = [HandMode.CLOSE if spread is None else HandMode.MOVE]  # CLOSE holds the spread
    modes += [HandMode.CLOSE if k in fingers else HandMode.STOP for k in (1, 2, 3)]
    targets = [0.0 if spread is None else spread, 0.0, 0.0, 0.0]
    return _run(sim, hand_command(modes, targets), config, should_stop)


def hand_move_to(sim: StationRunner, targets,
                 config: HandPrimitiveConfig = HandPrimitiveConfig(),
                 should_stop: Callable[[], bool] | None = None) -> HandResult:
    """Move ``[spread, finger1, finger2, finger3]`` [rad] (finger = proximal angle)."""
    return _run(sim, hand_command(HandMode.MOVE, targets), config, should_stop)
