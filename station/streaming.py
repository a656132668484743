"""Streaming timed arm trajectories to ``panda.position`` at the command period (libfranka's
1 kHz), through a :class:`station.protocols.StationRunner` only, so the same code drives the
twin and the real arm.

:class:`CommandStream` keeps every command as streamed (holds included): that is what the trial
log stores and what Franka's limits are checked on. A trajectory is streamed only if it carries
the check of Franka's limits at the stream's period, which ``motion``'s timing sets;
anything else is refused (:class:`UncheckedMotionError`) before a single command is sent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from station.errors import StationError
from station.protocols import SampledTrajectory, StationRunner

__all__ = ["CommandStream", "FollowResult", "UncheckedMotionError"]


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

    def play(self, trajectory: SampledTrajectory, settle_time: float) -> None:
        """Stream ``trajectory`` from now, then hold its end for ``settle_time`` [s]. Raises
        :class:`UncheckedMotionError` (and sends nothing) unless the trajectory's samples were
        checked against Franka's limits at this stream's period and it starts at
        :attr:`position` (the check covers the trajectory, not a jump onto it)."""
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
        start = self._tick(self.runner.time)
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
        self.runner.advance((n - 1) * dt + settle_time)

    def follow(self, trajectory: SampledTrajectory, settle_time: float,
               tolerance: float) -> FollowResult:
        """:meth:`play`, then compare the measured joints with the trajectory's end: arrived
        when the largest error is at most ``tolerance`` [rad]."""
        self.play(trajectory, settle_time)
        error = float(np.abs(self.runner.panda_q() - np.asarray(trajectory.q_end)).max())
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
