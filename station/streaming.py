"""Streaming timed arm trajectories to ``panda.position`` at the command period (libfranka's
1 kHz), through a :class:`station.protocols.StationRunner` only, so the same code drives the
twin and the real arm.

:class:`CommandStream` keeps every command as streamed (holds included): that is what the trial
log stores and what Franka's limits are checked on. A trajectory is streamed only if it carries
the check of Franka's limits at the stream's period, which ``motion``'s timing sets;
anything else is refused (:class:`UncheckedMotionError`) before a single command is sent.

A stop (:class:`StreamStop`: a plain ``requested()`` callable, e.g. a signal's flag, and the
function that plans the deceleration, ``motion.stopping`` for the trial) is read every
``check_interval`` [s] of station time while a motion streams. On a stop the samples not yet
sent are replaced, from the next tick (on hardware from ``replace_lead`` [s] ahead, the time the
sender process needs to get them), by a deceleration to rest along the same path, checked
against Franka's limits after the commands already sent; then its last sample is held. When no
such ramp is found, or the hardware sender already passed the cut, the motion streams on to its
end as planned. A stop that comes while the end is held cuts the settling short.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from station.errors import StationError
from station.protocols import SampledTrajectory, StationRunner

__all__ = ["CommandStream", "FollowResult", "StreamStop", "UncheckedMotionError"]

_log = logging.getLogger(__name__)

_STOP_HISTORY = 3
"""Commands before a cut that a stop ramp is planned and checked after (jerk: three backward
differences)."""


class UncheckedMotionError(StationError):
    """A trajectory was given for streaming that was not checked against Franka's limits at
    the stream's period, or that does not start at the last command sent (a jump); plan and
    time it with ``motion`` from :attr:`CommandStream.position` first."""


@dataclass(frozen=True)
class FollowResult:
    success: bool
    status: str
    """``arrived`` or ``tracking_error (<e> rad)``."""
    tracking_error: float
    """[rad] largest joint error after settling."""
    stopped: bool = False
    """A :class:`StreamStop` ended the motion (status ``stopped``; the arm holds where the
    stop brought it to rest)."""


@dataclass(frozen=True)
class StreamStop:
    """What stops a streaming motion: ``requested()`` says a stop is wanted (read between
    chunks of ``check_interval`` [s] station time); ``ramp(sent, remaining, period)`` gets the
    commands before the cut ((m, 7) [rad], oldest first) and the samples from it on ((r, 7)),
    and returns the commands to stream instead of ``remaining``, ending at rest and checked
    against Franka's limits after ``sent`` (``motion.stopping.stop_along_path``), or None when
    it found none (the motion then streams on as planned)."""

    requested: Callable[[], bool]
    ramp: Callable[[np.ndarray, np.ndarray, float], np.ndarray | None]
    check_interval: float = 0.05

    def __post_init__(self) -> None:
        if not self.check_interval > 0:
            raise StationError(f"StreamStop.check_interval must be > 0 s, got "
                               f"{self.check_interval}")


class CommandStream:
    """Streams timed trajectories to ``panda.position`` (zero-order hold of samples every
    ``period`` [s]) and records every command from its creation on, holds included."""

    max_start_jump: float = 1e-6
    """[rad] largest difference between a trajectory's first sample and the last command."""

    def __init__(self, runner: StationRunner, period: float = 1e-3):
        self.runner, self.period = runner, period
        self.t0 = self._tick(runner.time)
        self._segments: list[tuple[int, np.ndarray]] = []
        self._hold = np.asarray(runner.panda_q(), dtype=float)
        self._initial = self._hold.copy()
        runner.command_arm(lambda t, q=self._hold.copy(): q)

    def _tick(self, t: float) -> int:
        return int(round(t / self.period))

    @property
    def position(self) -> np.ndarray:
        """(7,) [rad] the last command sent (held now): where the next motion must start."""
        return self._hold.copy()

    def play(self, trajectory: SampledTrajectory, settle_time: float,
             stop: StreamStop | None = None) -> bool:
        """Stream ``trajectory`` from now, then hold its end for ``settle_time`` [s]. Raises
        :class:`UncheckedMotionError` (and sends nothing) unless the trajectory's samples were
        checked against Franka's limits at this stream's period and it starts at
        :attr:`position` (the check covers the trajectory, not a jump onto it). With ``stop``,
        returns True when a stop ended it early (see the module docstring; nothing is sent
        when the stop was requested before), False otherwise."""
        checked = getattr(trajectory, "checked_period", None)
        if checked is None or abs(checked - self.period) > 1e-12:
            raise UncheckedMotionError(
                f"refusing to stream a trajectory checked at period {checked} s (stream period "
                f"{self.period} s): time it with motion.time_joint_path first")
        _, Q = trajectory.sample(self.period)
        jump = float(np.abs(Q[0] - self._hold).max())
        if jump > self.max_start_jump:
            raise UncheckedMotionError(
                f"refusing to stream a trajectory that starts {jump:.4g} rad from the last "
                "command: plan it from CommandStream.position")
        if stop is not None and stop.requested():
            return True
        start = self._tick(self.runner.time)
        self._send(start, Q)
        duration = (len(Q) - 1) * self.period + settle_time
        if stop is None:
            self.runner.advance(duration)
            return False
        end = self.runner.time + duration
        while self.runner.time < end - 0.5 * self.period:
            if stop.requested():
                self._stop(start, Q, stop)
                return True
            self.runner.advance(min(stop.check_interval, end - self.runner.time))
        return False

    def _send(self, start: int, Q: np.ndarray) -> None:
        """Stream the samples ``Q`` from tick ``start`` (recorded, their last held after)."""
        dt, n = self.period, len(Q)

        def command(t: float, Q=Q, start=start) -> np.ndarray:
            k = int(math.floor(t / dt + 1e-6)) - start
            return Q[min(max(k, 0), n - 1)]

        self._segments.append((start, Q))
        self._hold = Q[-1].copy()
        if hasattr(self.runner, "command_samples"):  # a runner that streams in another process
            self.runner.command_samples(start, Q)
        else:
            self.runner.command_arm(command)

    def _stop(self, start: int, Q: np.ndarray, stop: StreamStop) -> None:
        """Replace the samples of the segment streaming from tick ``start`` that are not sent
        yet by ``stop.ramp``'s deceleration, and stream until it is at rest."""
        lead = max(1, round(getattr(self.runner, "replace_lead", 0.0) / self.period))
        cut = self._tick(self.runner.time) + lead - start  # the first sample replaced
        if cut < len(Q):
            ramp = stop.ramp(Q[max(0, cut - _STOP_HISTORY):cut], Q[cut:], self.period)
            if ramp is None:
                _log.warning("stop: no deceleration within Franka's limits from t=%.3f s; the "
                             "motion streams on to its end", (start + cut) * self.period)
            elif not np.array_equal(ramp, Q[cut:]) and self._replace(start, cut, Q, ramp):
                Q = self._segments[-1][1]
        rest = (start + len(Q) - 1) * self.period - self.runner.time
        if rest > 0:
            self.runner.advance(rest)

    def _replace(self, start: int, cut: int, Q: np.ndarray, ramp: np.ndarray) -> bool:
        """Stream ``ramp`` instead of ``Q[cut:]`` (the segment that started at tick
        ``start``); False when the runner's sender had already sent sample ``cut``."""
        new = np.vstack([Q[:cut], ramp])
        if hasattr(self.runner, "command_samples"):
            if not self.runner.replace_samples(cut, ramp):
                _log.warning("stop: the arm's sender had already passed t=%.3f s; the motion "
                             "streams on to its end", (start + cut) * self.period)
                return False
            self._segments[-1], self._hold = (start, new), new[-1].copy()
        else:
            self._segments.pop()
            self._send(start, new)
        _log.info("stop: decelerating along the path from t=%.3f s, at rest %.3f s later",
                  (start + cut) * self.period, len(ramp) * self.period)
        return True

    def follow(self, trajectory: SampledTrajectory, settle_time: float,
               tolerance: float, stop: StreamStop | None = None) -> FollowResult:
        """:meth:`play`, then compare the measured joints with the trajectory's end: arrived
        when the largest error is at most ``tolerance`` [rad]; ``stopped`` (not a success)
        when ``stop`` ended it, the error then against where it came to rest."""
        stopped = self.play(trajectory, settle_time, stop)
        target = self._hold if stopped else np.asarray(trajectory.q_end)
        error = float(np.abs(self.runner.panda_q() - target).max())
        if stopped:
            return FollowResult(False, "stopped", error, stopped=True)
        if error > tolerance:
            return FollowResult(False, f"tracking_error ({error:.3f} rad)", error)
        return FollowResult(True, "arrived", error)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(t (n,) [s] station time, Q (n, 7) [rad]): the command at every tick from the
        stream's creation to now."""
        end = self._tick(self.runner.time)
        Q = np.empty((end - self.t0 + 1, 7))
        hold, cursor = self._initial, self.t0
        for start, seg in self._segments:
            Q[cursor - self.t0:start - self.t0] = hold
            stop = min(start + len(seg), end + 1)
            Q[start - self.t0:stop - self.t0] = seg[:stop - start]
            hold, cursor = seg[-1], stop
        Q[cursor - self.t0:] = hold
        return (np.arange(self.t0, end + 1) * self.period), Q
