"""Real-time scheduling for the processes that must keep a 1 kHz cadence (the Panda's command
process and the driver stand-in): they ask the OS for ``SCHED_FIFO`` so that the host's
computing, on as few cores as a laptop has, cannot hold a command back.

``SCHED_FIFO`` needs root, ``CAP_SYS_NICE`` or an ``rtprio`` limit (``ulimit -r``; on the lab
PC e.g. ``@realtime - rtprio 99`` in ``/etc/security/limits.conf``). When it is refused the
process asks for a higher nice priority instead, and when that is refused too it runs at normal
priority with a warning. Linux's real-time throttling (``kernel.sched_rt_runtime_us``) keeps
a runaway real-time process from taking a core entirely.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys

from cell.paths import REPO_ROOT
from station.errors import StationError

__all__ = ["DEFAULT_REALTIME_PRIORITY", "NICE_FALLBACK", "StallProbe", "available_cpus",
           "check_priority", "request_realtime"]

_log = logging.getLogger(__name__)

DEFAULT_REALTIME_PRIORITY = 20
"""``SCHED_FIFO`` priority (1-99) asked for: above ordinary threads, below the kernel's own
real-time threads (which run at 50 and above on PREEMPT_RT kernels)."""
NICE_FALLBACK = -10
"""The nice value asked for when ``SCHED_FIFO`` is refused."""


def available_cpus(cgroup_root: str = "/sys/fs/cgroup") -> float:
    """The CPUs this process may use: the cores it may run on (its affinity), or fewer where
    its control group's CPU quota allows less (cgroup v2 ``cpu.max``, v1 ``cpu.cfs_quota_us``
    over ``cpu.cfs_period_us``). The Panda's command process keeps a 1 kHz cadence on a core of
    its own; the driver stand-in of dry runs needs another."""
    cpus = float(len(os.sched_getaffinity(0)))
    quota = None
    try:
        with open(os.path.join(cgroup_root, "cpu.max")) as f:
            limit, period = f.read().split()[:2]
        if limit != "max":
            quota = float(limit) / float(period)
    except (OSError, ValueError):
        try:
            with open(os.path.join(cgroup_root, "cpu", "cpu.cfs_quota_us")) as f:
                limit = float(f.read())
            with open(os.path.join(cgroup_root, "cpu", "cpu.cfs_period_us")) as f:
                period = float(f.read())
            if limit > 0 and period > 0:
                quota = limit / period
        except (OSError, ValueError):
            pass
    return min(cpus, quota) if quota is not None else cpus


def check_priority(priority: int) -> None:
    """StationError unless ``priority`` is 0 (ask for nothing) or a SCHED_FIFO priority."""
    if not isinstance(priority, int) or not 0 <= priority <= 99:
        raise StationError(f"realtime_priority must be 0 (ask for none) or 1-99 (SCHED_FIFO), "
                           f"got {priority!r}")


def request_realtime(priority: int = DEFAULT_REALTIME_PRIORITY, who: str = "this process"
                     ) -> str:
    """Ask for ``SCHED_FIFO`` at ``priority`` for the calling thread (and the threads it
    starts later); ``priority`` 0: ask for nothing. Returns what was granted:
    ``"SCHED_FIFO <n>"``, ``"nice <n>"`` or ``"normal"``."""
    check_priority(priority)
    if priority == 0:
        return "normal"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        _log.info("%s runs with SCHED_FIFO priority %d", who, priority)
        return f"SCHED_FIFO {priority}"
    except (AttributeError, OSError):
        pass
    try:
        os.setpriority(os.PRIO_PROCESS, 0, NICE_FALLBACK)
        _log.info("%s: SCHED_FIFO refused; runs at nice %d", who, NICE_FALLBACK)
        return f"nice {NICE_FALLBACK}"
    except (AttributeError, OSError):
        pass
    _log.warning("%s runs at normal priority (SCHED_FIFO and nice %d refused): the host's "
                 "computing can delay it; grant CAP_SYS_NICE or an rtprio limit (ulimit -r) "
                 "to the user that runs it", who, NICE_FALLBACK)
    return "normal"


_PROBE = """
import json, select, sys, time
from station.hardware.realtime import request_realtime
granted = request_realtime(int(sys.argv[1]), "the stall probe")
end = time.monotonic() + float(sys.argv[2])
interval, last, worst, over = float(sys.argv[3]), time.monotonic(), 0.0, 0
while last < end:
    ready = select.select([sys.stdin], [], [], interval)[0]
    now = time.monotonic()
    worst, over, last = max(worst, now - last), over + (now - last > 0.005), now
    if ready:
        break
print(json.dumps({"granted": granted, "worst": worst, "over_5ms": over}), flush=True)
"""


class StallProbe:
    """An idle process at a real-time priority (by default the one the Panda's command process
    asks for; 0: normal priority) that only sleeps ``interval`` [s] at a time and measures how
    late it wakes: what the machine itself does to a real-time process (a hypervisor's steal, a
    container's CPU quota), apart from any code of this project. Runs from :meth:`start` until
    :meth:`stop` (or ``seconds``); then ``worst`` [s] is its largest stall, ``over_5ms`` the
    count of stalls over 5 ms and ``granted`` the scheduling it got (``request_realtime``)."""

    def __init__(self, priority: int = DEFAULT_REALTIME_PRIORITY, seconds: float = 3600.0,
                 interval: float = 0.0005) -> None:
        check_priority(priority)
        if not 0.0 < interval <= 0.005:
            raise StationError(f"StallProbe interval must be in (0, 5 ms], got {interval} s")
        self.priority, self.seconds = priority, seconds
        self.interval = interval
        self.worst: float | None = None
        self.over_5ms: int | None = None
        self.granted: str | None = None
        self._process: subprocess.Popen | None = None

    def start(self) -> StallProbe:
        self._process = subprocess.Popen(
            [sys.executable, "-c", _PROBE, str(self.priority), str(self.seconds),
             str(self.interval)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=REPO_ROOT)
        return self

    def stop(self, timeout: float = 30.0) -> StallProbe:
        """Ends the probe and reads what it measured (StationError if it did not say)."""
        if self._process is None:
            raise StationError("StallProbe.stop() before start()")
        out, _ = self._process.communicate(input="", timeout=timeout)
        self._process = None
        try:
            result = json.loads(out.strip().splitlines()[-1])
        except (IndexError, ValueError) as error:
            raise StationError(f"the stall probe printed no result ({out!r})") from error
        self.worst, self.over_5ms, self.granted = (float(result["worst"]),
                                                   int(result["over_5ms"]), result["granted"])
        return self

    def __enter__(self) -> StallProbe:
        return self.start()

    def __exit__(self, *exc) -> None:
        if self._process is not None:
            self.stop()
