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

import logging
import os

from station.errors import StationError

__all__ = ["DEFAULT_REALTIME_PRIORITY", "NICE_FALLBACK", "check_priority", "request_realtime"]

_log = logging.getLogger(__name__)

DEFAULT_REALTIME_PRIORITY = 20
"""``SCHED_FIFO`` priority (1-99) asked for: above ordinary threads, below the kernel's own
real-time threads (which run at 50 and above on PREEMPT_RT kernels)."""
NICE_FALLBACK = -10
"""The nice value asked for when ``SCHED_FIFO`` is refused."""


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
