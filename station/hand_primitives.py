"""Hand primitives acting only through ``hand.command`` and ``hand.state``: open, close until
stall, move to. Each returns a :class:`HandResult` (no exceptions for a failed motion)."""

from __future__ import annotations

import time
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
    """``done``, ``timeout``."""
    state: HandState
    duration: float
    """[s] simulated."""
    wall_time: float
    """[s]."""


def _run(sim: StationRunner, command, config: HandPrimitiveConfig) -> HandResult:
    start, wall = sim.time, time.perf_counter()
    sim.command_hand(command)
    sim.advance(config.check_period)  # let the driver see the new command
    finished = sim.advance_until(lambda: all(sim.hand_state().done), config.timeout,
                                 config.check_period)
    if finished:
        sim.advance(config.settle_time)
    return HandResult(finished, "done" if finished else "timeout", sim.hand_state(),
                      sim.time - start, time.perf_counter() - wall)


def hand_open(sim: StationRunner,
              config: HandPrimitiveConfig = HandPrimitiveConfig()) -> HandResult:
    """Open all fingers to 0 rad (spread held)."""
    return _run(sim, hand_command(HandMode.OPEN), config)


def hand_close_until_stall(sim: StationRunner, spread: float | None = None,
                           config: HandPrimitiveConfig = HandPrimitiveConfig(),
                           fingers: tuple[int, ...] = (1, 2, 3)) -> HandResult:
    """Close ``fingers`` (1..3; default all) until each stalls or reaches its limit, the others
    held (spread held, or moved to ``spread`` [rad] at the same time)."""
    modes = [HandMode.CLOSE if spread is None else HandMode.MOVE]  # CLOSE holds the spread
    modes += [HandMode.CLOSE if k in fingers else HandMode.STOP for k in (1, 2, 3)]
    targets = [0.0 if spread is None else spread, 0.0, 0.0, 0.0]
    return _run(sim, hand_command(modes, targets), config)


def hand_move_to(sim: StationRunner, targets,
                 config: HandPrimitiveConfig = HandPrimitiveConfig()) -> HandResult:
    """Move ``[spread, finger1, finger2, finger3]`` [rad] (finger = proximal angle)."""
    return _run(sim, hand_command(HandMode.MOVE, targets), config)
