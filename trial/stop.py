"""Clean stops of a trial series: Ctrl-C (SIGINT) or SIGTERM ends the current step, not the
process in the middle of it.

``stop_on_signals()`` installs handlers that only set a :class:`StopRequest`; the trial checks
it between stages and between the phases of the execution (``StopRequest.check``), and the long
computations of the stages read it as a plain ``should_stop`` callable (the lower layers do not
import ``trial``): the object's SDF grid between chunks of its queries, SA's annealing after
each of its 200 blocks, Multi-FinGAN's sampling between chunks of its refinement, the evaluation
between chunks of 64 candidates, planning inside every IK solve and path search. A computation a
stop ended raises ``cell.errors.ComputationStopped`` (or returns ``stopped``), and the trial is
aborted "during" that stage. The longest time between two reads, measured on the completed mug
and cracker box (``benchmarks/bench_stop_latency.py --set ycb --split val --object 025_mug
--grasp-source multifingan``): 0.25 s in the grid, 0.2 s in the sampling, 0.6 s in SA, 0.45 s
in the evaluation, 0.3 s in planning, 0.95 s building the twin and settling the object; SIGTERM
during the mug's evaluation: the trial aborted 0.03 s later and the app exited 1.1-1.5 s after
the signal (``apps/run_grasp_trial.py --set ycb --split val --object 025_mug --grasp-source
multifingan``; about 1.2 s of it is Python's exit). A motion that is streaming reads it too
(:func:`stream_stop`, every 50 ms of station time): it then decelerates to rest along its own
path, within Franka's limits (``motion.stopping``: the shortest blend of 0.2, 0.4 or 0.8 s that
passes the 1 kHz check; a motion that ends sooner is left to end; with no blend that passes, or
a hardware sender that got the stop too late, the phase finishes as planned), and the arm then
holds there (the twin's Panda driver and the cell's sender hold what they were last sent; the
stream sends nothing more). A hand motion reads it every ``check_period`` (10 ms) and its motors
are then told to hold where they are (``station.hand_primitives``). The trial ends as
``aborted``, is logged as such (and left out of success rates), and the app prints the series
summary and exits :func:`exit_code` (130 for SIGINT, 143 for SIGTERM, the shell's convention).
A second signal while stopping raises ``KeyboardInterrupt`` at once.
"""

from __future__ import annotations

import logging
import signal
from collections.abc import Iterator
from contextlib import contextmanager

from trial.errors import TrialError

__all__ = ["ABORTED_STAGE", "StopRequest", "TrialAborted", "exit_code", "stop_on_signals",
           "stream_stop"]

_log = logging.getLogger(__name__)

ABORTED_STAGE = "aborted"
"""``failed_stage`` of a trial stopped by a signal (not a verdict on the grasp)."""


class TrialAborted(TrialError):
    """The trial was stopped by a signal before its verdict."""

    def __init__(self, signal_name: str, where: str) -> None:
        super().__init__(f"stopped by {signal_name} {where}")
        self.signal_name, self.where = signal_name, where


class StopRequest:
    """Set by a signal handler (or by hand in tests); read between steps."""

    def __init__(self) -> None:
        self.signum: int | None = None

    @property
    def requested(self) -> bool:
        return self.signum is not None

    @property
    def signal_name(self) -> str:
        return "" if self.signum is None else signal.Signals(self.signum).name

    def request(self, signum: int = signal.SIGINT) -> None:
        self.signum = int(signum)

    def check(self, where: str) -> None:
        """Raise :class:`TrialAborted` when a stop was requested (``where``: e.g. "before
        planning")."""
        if self.signum is not None:
            raise TrialAborted(self.signal_name, where)


def stream_stop(stop: StopRequest | None, config=None):
    """What a streaming motion reads (``station.streaming.StreamStop``): ``stop``'s request,
    and the deceleration along the motion's path planned and checked against Franka's limits
    by ``motion.stopping.stop_along_path`` (``config``: its ``StopRampConfig``). None for no
    ``stop``."""
    if stop is None:
        return None
    from motion.stopping import stop_along_path
    from station.streaming import StreamStop

    def ramp(sent, remaining, period):
        planned = stop_along_path(sent, remaining, period, config)
        _log.info("stop of a streaming motion: %s", planned.status)
        return planned.samples

    return StreamStop(lambda: stop.requested, ramp)


def exit_code(stop: StopRequest) -> int:
    """128 + the signal number (130 SIGINT, 143 SIGTERM); 0 when no stop was requested."""
    return 0 if stop.signum is None else 128 + stop.signum


@contextmanager
def stop_on_signals(stop: StopRequest | None = None) -> Iterator[StopRequest]:
    """SIGINT and SIGTERM set ``stop`` instead of interrupting; the previous handlers are
    restored on exit. A second signal raises KeyboardInterrupt."""
    stop = stop or StopRequest()

    def handler(signum, frame) -> None:
        if stop.requested:
            raise KeyboardInterrupt
        stop.request(signum)
        _log.warning("%s: stopping after the current step (the arm holds); send it again to "
                     "stop at once", signal.Signals(signum).name)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
