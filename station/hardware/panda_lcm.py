"""The real Panda through drake-franka-driver's LCM protocol: ``lcmt_panda_command`` out on
``PANDA_COMMAND``, ``lcmt_panda_status`` in on ``PANDA_STATUS`` (channel names from the scenario's
``PandaDriver``, the URL from its ``lcm_bus``), position mode.

Design (why the diagram runs in a process of its own): the host computes for seconds at a
time (perception, grasp sampling, planning, in Python that holds its interpreter's lock for tens
of ms; a thread gave 32 ms gaps, measured), and the arm must receive a command every 1 ms all
the while. So :class:`PandaLcmArm` starts a sender process that runs the Panda's hardware
diagram (``station.hardware.panda_lcm_diagram``: Drake's ``LcmInterfaceSystem``,
``PandaStatusReceiver`` and ``PandaCommandSender``, the C++-serialized LCM subscriber and 1 kHz
publisher) in real time on the wall clock. Every tick it

- publishes the command of that tick: the sample of the checked trajectory being streamed
  (:meth:`PandaLcmArm.play`: samples and the tick of the first), or the hold position; when it
  wakes late the simulator runs every tick it owes, in order, so the *sequence* of commands is
  exactly the checked 1 kHz samples (none skipped or repeated), and the lateness shows as a gap
  between sends (``max_gap``, measured); a stop (:meth:`PandaLcmArm.replace`) replaces the
  samples of the streaming motion from a given sample on by a checked deceleration, only while
  that sample is not yet due (the sender answers whether it took it: a late stop never jumps);
- runs the watchdog: a status older than ``status_timeout`` (100 ms), a fresh one whose
  measured position is further than ``tracking_tolerance`` from the command the driver reports
  it was tracking (``joint_position_desired``), or a process ``stall_timeout`` behind the wall
  clock while moving, stops the motion: from the next tick it sends the last measured
  position, held, refuses further motions and reports the fault; :meth:`PandaLcmArm.check`
  raises it in the host (``PandaFaultError``) so the trial fails with that reason.

Host and sender share the tick, the last status and the last command through shared memory and
talk through a pipe (motions and holds in, faults out). The sender is a ``spawn`` process: a
script that uses :class:`PandaLcmArm` needs the ``if __name__ == "__main__":`` guard.

Command ``utime`` is wall-clock time in microseconds since the epoch, as the driver compares it
with its own clock (``cell.panda.PANDA_DRIVER_EXPIRE``): ``PandaCommandSender`` stamps the
context's time, and the context starts at the wall-clock time. Station time
(:attr:`PandaLcmArm.time`) is the tick clock ``k * period`` from the first tick, the clock the
``function`` of
:meth:`PandaLcmArm.command` is evaluated on (``station.streaming.CommandStream`` plays
trajectories on it).

The sender asks for ``SCHED_FIFO`` (``station.hardware.realtime``;
``PandaLcmConfig.realtime_priority``) before its threads start, and falls back to nice -10, then to
normal priority with a warning. It never waits for the host: its writes to the shared state are
skipped for a tick when the host holds the lock (:func:`write_shared_unless_busy`). Under three busy
processes and a busy host on 2 cores, the largest gap between two sends was 2.4-2.7 ms with it and
46-52 ms without. The gap is measured (``max_gap``, logged when the arm stops and in each hardware
trial's log record) and benchmarked (``benchmarks/bench_panda_stream.py``, against the 20 ms target
of ``docs/hardware.md``); the tests require only what the driver does, no pause as long as its
``--expire_sec``, since a virtual machine's hypervisor can stall any process. The driver keeps
the last command while none arrives, and the jitter within a gap reaches the robot smoothed:
the driver takes the latest command at each of its ticks, through libfranka's rate limiter and
its 30 Hz low-pass. A C++ sender would bound the jitter; the protocol to it would stay this
one.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cell.panda import (
    PANDA_COMMAND_PERIOD,
    PANDA_DRIVER_EXPIRE,
    PANDA_JOINTS,
)
from station.errors import CellFaultError
from station.hardware.realtime import DEFAULT_REALTIME_PRIORITY, available_cpus, check_priority

__all__ = ["PandaFaultError", "PandaLcmArm", "PandaLcmConfig", "PandaStatus",
           "PandaTimeoutError", "decode_status", "wall_utime"]

_log = logging.getLogger(__name__)
N = len(PANDA_JOINTS)


class PandaFaultError(CellFaultError):
    """The arm stopped streaming motion (status silent, tracking lost, start too far); the
    message says which and what the arm does now (it holds)."""


class PandaTimeoutError(PandaFaultError):
    """No ``PANDA_STATUS`` arrived: is drake-franka-driver (or ``apps/panda_lcm_sim.py``)
    running on this LCM URL and channel?"""


@dataclass(frozen=True)
class PandaLcmConfig:
    lcm_url: str
    command_channel: str = "PANDA_COMMAND"
    status_channel: str = "PANDA_STATUS"
    period: float = PANDA_COMMAND_PERIOD
    """[s] between commands."""
    status_timeout: float = 0.1
    """[s] a status older than this stops motion streaming."""
    tracking_tolerance: float = 0.05
    """[rad] largest measured - commanded joint difference while streaming (the impedance
    controller lags by a few mrad at the planner's speeds)."""
    start_tolerance: float = 0.01
    """[rad] a motion starts only if the measured position is this close to its first sample."""
    connect_timeout: float = 3.0
    """[s] waited for the first status."""
    stall_timeout: float = PANDA_DRIVER_EXPIRE
    """[s] a command process this far behind the wall clock while streaming a motion stops it
    (the driver would drop its commands as stale)."""
    realtime_priority: int = DEFAULT_REALTIME_PRIORITY
    """``SCHED_FIFO`` priority the command process asks for (``station.hardware.realtime``; 0:
    none)."""

    def __post_init__(self) -> None:
        check_priority(self.realtime_priority)  # here, not first in the command process


@dataclass(frozen=True)
class PandaStatus:
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    q_desired: np.ndarray
    """[rad] the command the driver was tracking when it measured ``q``."""
    utime: int
    """[us] the driver's wall clock."""
    control_mode: int
    robot_mode: int
    received: float
    """[s] monotonic time it was received here."""


def wall_utime() -> int:
    """[us] wall clock since the epoch (what the driver compares a command's utime with)."""
    return int(time.time() * 1e6)


def decode_status(data: bytes, received: float) -> PandaStatus:
    from drake import lcmt_panda_status

    msg = lcmt_panda_status.decode(data)
    if msg.num_joints != N:
        raise PandaFaultError(f"PANDA_STATUS has {msg.num_joints} joints, expected {N}")
    desired = np.array(msg.joint_position_desired, dtype=float)
    if desired.shape != (N,):
        desired = np.full(N, np.nan)
    return PandaStatus(np.array(msg.joint_position), np.array(msg.joint_velocity),
                       np.array(msg.joint_torque), desired, int(msg.utime),
                       int(msg.control_mode), int(msg.robot_mode), received)


class PandaLcmArm:
    """The arm's 1 kHz command process and status watchdog (see the module docstring)."""

    def __init__(self, config: PandaLcmConfig) -> None:
        import multiprocessing

        self.config = config
        self._context = multiprocessing.get_context("spawn")
        self._shared = self._context.Array("d", _SHARED_SIZE)
        self._conn = None
        self._process = None
        self._fault: str | None = None
        self.scheduling: str | None = None
        """What the command process was granted (``station.hardware.realtime``), once started."""
        self._fault_time: float | None = None
        self._replaced: tuple | None = None
        """The sender's answer to the last :meth:`replace`: (index, taken)."""

    # -- life cycle ------------------------------------------------------------------------
    def start(self) -> None:
        """Start the sender process: it waits for the first status, then holds the measured
        position at 1 kHz. PandaTimeoutError (nothing sent) when no status comes."""
        parent, child = self._context.Pipe()
        self._conn = parent
        self._process = self._context.Process(target=_sender_main,
                                              args=(self.config, child, self._shared),
                                              name="panda-lcm-1kHz", daemon=True)
        self._process.start()
        wait = self.config.connect_timeout + 30.0  # the process imports pydrake first
        if not parent.poll(wait):
            self.stop()
            raise PandaTimeoutError("the Panda command process did not start")
        kind, *rest = parent.recv()
        if kind != "ready":
            self.stop()
            raise PandaTimeoutError(rest[0])
        self.scheduling = rest[0]
        _log.info("Panda over LCM: holding %s (command process: %s)",
                  np.round(self.status.q, 3).tolist(), self.scheduling)
        cpus = available_cpus()
        if cpus < 2:
            _log.warning("this process may use %.2g CPU(s): the Panda's command process needs "
                         "a core of its own beside the host's computing, or commands will come "
                         "late; run on a machine (or container) with at least 2 CPUs", cpus)

    def stop(self) -> None:
        """Stop sending (the driver then holds the last command it received)."""
        if self._process is None:
            return
        if self._process.is_alive():
            try:
                self._conn.send(("stop",))
            except (BrokenPipeError, OSError):
                pass
            self._process.join(timeout=5.0)
            if self._process.is_alive():
                self._process.terminate()
        self._poll()
        self._process = None
        _log.info("the Panda command process (%s) sent %d commands; the largest gap between "
                  "two sends was %.1f ms", self.scheduling, self.sent, self.max_gap * 1e3)

    def __enter__(self) -> PandaLcmArm:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- state shared by the sender ------------------------------------------------------------
    def _read(self) -> np.ndarray:
        with self._shared.get_lock():
            return np.frombuffer(self._shared.get_obj(), dtype=float).copy()

    @property
    def time(self) -> float:
        """[s] station time: the tick clock of the command process."""
        return float(self._read()[_TICK]) * self.config.period

    @property
    def status(self) -> PandaStatus:
        values = self._read()
        if values[_HAS_STATUS] == 0.0:
            raise PandaTimeoutError(f"no {self.config.status_channel} received on "
                                    f"{self.config.lcm_url}")
        return PandaStatus(values[_Q:_Q + N].copy(), values[_V:_V + N].copy(),
                           values[_TAU:_TAU + N].copy(), np.full(N, np.nan),
                           int(values[_UTIME]),
                           int(values[_MODE]), int(values[_ROBOT_MODE]),
                           float(values[_RECEIVED]))

    @property
    def sent(self) -> int:
        """Commands sent since start (one per tick)."""
        return int(self._read()[_TICK])

    @property
    def max_gap(self) -> float:
        """[s] longest time between two sends since start."""
        return float(self._read()[_MAX_GAP])

    @property
    def last_sent(self) -> np.ndarray:
        return self._read()[_LAST:_LAST + N].copy()

    # -- commands --------------------------------------------------------------------------
    def hold(self, q) -> None:
        """Hold ``q`` [rad] from the next tick."""
        self.check()
        self._conn.send(("hold", np.asarray(q, dtype=float).copy()))

    def play(self, start_tick: int, samples: np.ndarray) -> None:
        """Send ``samples[k - start]`` at tick k, ``start`` = ``start_tick`` or, when the
        sender gets the samples after that tick, the tick it gets them (so no sample is ever
        skipped; the motion then runs that many ms late); the first before, the last after:
        a checked trajectory's 1 kHz samples."""
        self.check()
        self._conn.send(("play", int(start_tick), np.asarray(samples, dtype=float).copy()))

    def replace(self, index: int, samples: np.ndarray, timeout: float = 1.0) -> bool:
        """Replace the streaming motion's samples from ``samples[index]`` (of the last
        :meth:`play`) on by ``samples`` (a stop's deceleration, checked after the samples
        before ``index``): True when the sender took them, False when it had already sent
        sample ``index`` or no motion streams (then the motion goes on as planned).
        PandaFaultError on a fault, or when the sender does not answer within ``timeout``
        [s] wall time."""
        self.check()
        self._replaced = None
        self._conn.send(("replace", int(index), np.asarray(samples, dtype=float).copy()))
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.check()
            if self._replaced is not None and self._replaced[0] == int(index):
                return bool(self._replaced[1])
            time.sleep(0.001)
        raise PandaFaultError(f"the Panda command process did not answer a stop within "
                              f"{timeout:.1f} s")

    def check_start(self, q_start) -> None:
        """PandaFaultError unless the measured position is within ``start_tolerance`` of the
        motion's first sample (then nothing is sent)."""
        error = float(np.abs(self.status.q - np.asarray(q_start, dtype=float)).max())
        if error > self.config.start_tolerance:
            raise PandaFaultError(
                f"the arm is {error:.4f} rad from the planned start (tolerance "
                f"{self.config.start_tolerance} rad); nothing moved: plan from the measured "
                "position")

    def _poll(self) -> None:
        try:
            while self._conn is not None and self._conn.poll(0):
                kind, *rest = self._conn.recv()
                if kind == "fault" and self._fault is None:
                    self._fault, self._fault_time = rest
                    _log.error("Panda: %s; holding the last measured position", self._fault)
                elif kind == "replaced":
                    self._replaced = tuple(rest)
        except (EOFError, OSError):
            if self._fault is None and self._process is not None:
                self._fault, self._fault_time = ("the Panda command process ended",
                                                 time.monotonic())

    @property
    def fault(self) -> str | None:
        self._poll()
        return self._fault

    @property
    def fault_time(self) -> float | None:
        """[s] monotonic time the fault was detected."""
        self._poll()
        return self._fault_time

    def check(self) -> None:
        """Raise the fault the sender detected, if any."""
        self._poll()
        if self._fault is not None:
            raise PandaFaultError(self._fault)


# -- the sender process ----------------------------------------------------------------------
(_TICK, _MAX_GAP, _HAS_STATUS, _RECEIVED, _UTIME, _MODE, _ROBOT_MODE) = range(7)
_Q, _V, _TAU, _LAST = 7, 7 + N, 7 + 2 * N, 7 + 3 * N
_SHARED_SIZE = 7 + 4 * N


HOST_POLL_TICKS = 4
"""Ticks the sender's simulator advances between two reads of the host's pipe."""


def write_shared_unless_busy(shared, write: Callable[[np.ndarray], None]) -> bool:
    """``write(values)`` on the shared array under its lock, only if the lock is free now
    (False: skipped). The sender must never wait for the host: the host holds the lock only to
    copy the values, but a host thread can lose its interpreter's lock between the copy's
    bytecodes and keep the shared one for milliseconds (a priority inversion: blocking here
    gave 7-12 ms gaps between sends under load, measured). Every value written is rewritten at
    the next tick or status, so a skipped write is one tick late, never lost for good."""
    lock = shared.get_lock()
    if not lock.acquire(block=False):
        return False
    try:
        write(np.frombuffer(shared.get_obj(), dtype=float))
    finally:
        lock.release()
    return True


class _StatusTap:
    """The latest ``PANDA_STATUS`` decoded in Python (its arrival time, ``utime``, modes and
    the joint count, which ``PandaStatusReceiver`` does not give), for the watchdog and the
    host."""

    def __init__(self, shared) -> None:
        self.shared = shared
        self.latest: PandaStatus | None = None
        self.error: str | None = None

    def __call__(self, data: bytes) -> None:
        try:
            status = decode_status(data, time.monotonic())
        except (PandaFaultError, ValueError) as error:
            self.error = self.error or str(error)
            return
        self.latest = status

        def write(values: np.ndarray) -> None:
            values[_Q:_Q + N], values[_V:_V + N] = status.q, status.v
            values[_TAU:_TAU + N] = status.tau
            values[_HAS_STATUS], values[_RECEIVED] = 1.0, status.received
            values[_UTIME], values[_MODE] = status.utime, status.control_mode
            values[_ROBOT_MODE] = status.robot_mode

        write_shared_unless_busy(self.shared, write)


class _Sender:
    """Runs the Panda's hardware diagram (``station.hardware.panda_lcm_diagram``) in real time on
    the wall clock, in its own process, so the host's computing (which holds its interpreter's
    lock) never delays a command."""

    def __init__(self, config: PandaLcmConfig, conn, shared, scheduling: str) -> None:
        from pydrake.lcm import DrakeLcm

        self.config, self.conn, self.shared = config, conn, shared
        self.scheduling = scheduling
        """What ``station.hardware.realtime.request_realtime`` granted this process."""
        self.lcm = DrakeLcm(config.lcm_url)
        self.tap = _StatusTap(shared)
        self.lcm.Subscribe(config.status_channel, self.tap)
        self.last_send: float | None = None
        self.max_gap = 0.0
        self.reported = False
        self.first_tick: int | None = None

    def _on_tick(self, tick: int, q: np.ndarray) -> None:
        """After tick ``tick`` (periods since the epoch) was published: the host counts ticks
        from the first one (station time)."""
        if self.first_tick is None:
            self.first_tick = tick
        tick -= self.first_tick
        sent_at = time.monotonic()
        if self.last_send is not None:
            self.max_gap = max(self.max_gap, sent_at - self.last_send)
        self.last_send = sent_at

        def write(values: np.ndarray) -> None:
            values[_TICK], values[_MAX_GAP] = tick + 1, self.max_gap
            values[_LAST:_LAST + N] = q

        write_shared_unless_busy(self.shared, write)

    def _messages(self, player, player_context, tick: int) -> bool:
        """The host's messages; ``tick``: the last published (periods since the epoch), the
        host's ticks are counted from the first."""
        from station.hardware.panda_lcm_diagram import with_hold, with_play, with_replacement

        while self.conn.poll(0):
            kind, *rest = self.conn.recv()
            if kind == "stop":
                return False
            if player.fault is not None:
                continue  # after a fault only the hold of the last measured position
            stream = player.stream(player_context)
            if kind == "hold":
                player.set_stream(player_context, with_hold(stream, rest[0]))
            elif kind == "play":
                # The pipe takes a few ms: a start tick already passed would skip the first
                # samples (a jump); the motion starts at the next tick instead, sample 0 first.
                start = max(rest[0] + self.first_tick, tick + 1)
                player.set_stream(player_context, with_play(stream, start, rest[1]))
            elif kind == "replace":
                # By sample index, not tick: a motion that started late keeps its samples.
                replaced = with_replacement(stream, rest[0], rest[1], tick + 1)
                if replaced is not None:
                    player.set_stream(player_context, replaced)
                self.conn.send(("replaced", rest[0], replaced is not None))
        return True

    def _report(self, player) -> None:
        if player.fault is not None and not self.reported:
            self.reported = True
            self.conn.send(("fault", player.fault, player.fault_time))

    def run(self) -> None:
        from station.hardware.panda_lcm_diagram import MakePandaLcmDiagram, start_on_wall_clock

        config = self.config
        deadline = time.monotonic() + config.connect_timeout
        while self.tap.latest is None and time.monotonic() < deadline:
            self.lcm.HandleSubscriptions(10)
        if self.tap.latest is None:
            self.conn.send(("timeout", f"no {config.status_channel} on {config.lcm_url} within "
                            f"{config.connect_timeout:.1f} s: start drake-franka-driver (or "
                            "apps/panda_lcm_sim.py for a dry run) with the same --lcm_url and "
                            "channels"))
            return
        station = MakePandaLcmDiagram(config, self.lcm, self.tap, self._on_tick)
        simulator = start_on_wall_clock(station, self.tap.latest.q)
        context = simulator.get_mutable_context()
        player, player_context = station.player, station.player.GetMyMutableContextFromRoot(
            context)
        self.conn.send(("ready", self.scheduling))
        try:
            while self._messages(player, player_context, player.tick(context.get_time())):
                # The host's messages are read every HOST_POLL_TICKS ticks (each return to
                # Python costs ~0.1 ms of the 1 ms tick); the commands go out every tick.
                simulator.AdvanceTo(context.get_time() + HOST_POLL_TICKS * config.period)
                self._report(player)
        except Exception as error:  # the diagram failed: nothing more is sent
            _log.exception("the Panda command process failed")
            self.conn.send(("fault", f"the Panda command process failed ({error}); the driver "
                            "keeps the last command it received", time.monotonic()))


def _sender_main(config: PandaLcmConfig, conn, shared) -> None:
    import signal

    from station.hardware.realtime import request_realtime

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the host decides when to stop
    # Before the LCM's threads start, so that they inherit the policy.
    scheduling = request_realtime(config.realtime_priority, "the Panda command process")
    _Sender(config, conn, shared, scheduling).run()
