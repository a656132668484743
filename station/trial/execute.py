"""Execution of a planned grasp on the station, through its ports only: pre-shape the hand,
stream the arm's trajectories to ``panda.position`` at 1 kHz, close until stall, lift, return,
rotate. :class:`CommandStream` keeps every command as streamed (holds included), which is what
the trial log stores and what Franka's limits are checked on.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from station.hand_primitives import hand_close_until_stall, hand_move_to

__all__ = ["CommandStream", "ExecutionConfig", "ExecutionResult", "execute_plan"]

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


class CommandStream:
    """Streams timed trajectories to ``panda.position`` (zero-order hold of 1 kHz samples) and
    records every command from its creation on, holds included."""

    def __init__(self, sim, period: float = 1e-3):
        self.sim, self.period = sim, period
        self.t0 = self._tick(sim.time)
        self._segments: list[tuple[int, np.ndarray]] = []
        self._hold = np.asarray(sim.panda_q(), dtype=float)
        self._initial = self._hold.copy()
        sim.command_arm(lambda t, q=self._hold.copy(): q)

    def _tick(self, t: float) -> int:
        return int(round(t / self.period))

    def play(self, trajectory, settle_time: float) -> None:
        """Stream ``trajectory`` (``planner.motion.timing.TimedTrajectory``) from now, then hold
        its end for ``settle_time`` [s]."""
        _, Q = trajectory.sample(self.period)
        start = self._tick(self.sim.time)
        dt, n = self.period, len(Q)

        def command(t: float, Q=Q, start=start) -> np.ndarray:
            k = int(math.floor(t / dt + 1e-6)) - start
            return Q[min(max(k, 0), n - 1)]

        self._segments.append((start, Q))
        self._hold = Q[-1].copy()
        self.sim.command_arm(command)
        self.sim.advance((n - 1) * dt + settle_time)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(t (n,) [s] simulation time, Q (n, 7) [rad]): the command at every 1 kHz tick from
        the stream's creation to now."""
        end = self._tick(self.sim.time)
        Q = np.empty((end - self.t0 + 1, 7))
        hold, cursor = self._initial, self.t0
        for start, seg in self._segments:
            Q[cursor - self.t0:start - self.t0] = hold
            stop = min(start + len(seg), end + 1)
            Q[start - self.t0:stop - self.t0] = seg[:stop - start]
            hold, cursor = seg[-1], stop
        Q[cursor - self.t0:] = hold
        return (np.arange(self.t0, end + 1) * self.period), Q


def _arm(sim, stream, motion, config: ExecutionConfig, result: ExecutionResult) -> bool:
    stream.play(motion.trajectory, config.settle_time)
    error = float(np.abs(sim.panda_q() - motion.trajectory.q_end).max())
    result.tracking_error[motion.name] = error
    if error > config.tracking_tolerance:
        result.status = f"{motion.name}: tracking_error ({error:.3f} rad)"
        return False
    return True


def _flags(values) -> str:
    return "".join("1" if v else "0" for v in values)


def execute_plan(sim, stream: CommandStream, plan, q_preshape, config: ExecutionConfig =
                 ExecutionConfig()) -> ExecutionResult:
    """Run ``plan`` (a successful ``planner.motion.PlanResult``) with the hand pre-shaped to
    ``q_preshape`` (grasp vector [rad]; the fingers' motors go to the proximal angles); stops
    at the first failing phase."""
    start, wall = sim.time, time.perf_counter()
    result = ExecutionResult(False, "")
    motions = {m.name: m for m in plan.motions}
    q = np.asarray(q_preshape, dtype=float)
    steps = [("preshape", lambda: hand_move_to(sim, [q[0], q[1], q[2], q[3]]))]
    steps += [(name, motions[name]) for name in ("pregrasp", "approach")]
    steps += [("close", lambda: hand_close_until_stall(sim))]
    steps += [(name, motions[name]) for name in ("lift", "return")]
    steps += [(m.name, m) for m in plan.motions if m.name.startswith("rotate")]
    for name, step in steps:
        if callable(step):
            outcome = step()
            ok = outcome.success
            if not ok:
                st = outcome.state
                result.status = (f"{name}: {outcome.status} (done {_flags(st.done)}, stalled "
                                 f"{_flags(st.stalled)}, breakaway {_flags(st.breakaway)}, "
                                 f"q {np.round(st.grasp_q, 2).tolist()})")
        else:
            ok = _arm(sim, stream, step, config, result)
        result.phases[name] = ok
        if not ok:
            break
    else:
        result.success, result.status = True, "ok"
    result.sim_time, result.wall_time = sim.time - start, time.perf_counter() - wall
    return result
