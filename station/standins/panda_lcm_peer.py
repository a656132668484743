"""A stand-in for drake-franka-driver, for dry runs and tests (``apps/panda_lcm_sim.py`` runs it
as a process of its own): it speaks the driver's LCM protocol and simulates the arm
kinematically.

What it does as the driver does (``cell.panda``, FACTS): it publishes ``lcmt_panda_status``
every 1 ms tick with ``utime`` the wall clock; it takes ``lcmt_panda_command`` only in position
mode (``control_mode_expected = 1``, 7 positions, no velocities or torques; anything else is a
protocol error it reports and exits on, as the real control loop throws) and only while fresh
(``|now - utime| <= expire``), else it keeps the last command; each 1 ms tick the arm follows
the latest command taken. It receives through the ``lcm`` package with a deep subscription
queue, so that every command sent is recorded (Drake's ``DrakeLcm`` keeps only the latest
message per subscription, as a driver needs, which would hide what the host sent). The arm
follows the command through a first-order lag of ``lag`` seconds (the impedance controller's
few-ms delay), which is all the host can observe of it.

Faults to rehearse the host's watchdog: ``drop_status_after`` [s] stops publishing status while
still taking commands, ``stop_after`` [s] stops everything, ``latency`` [s] delays each status.
Every command taken is recorded (receive time, utime, q) and written to ``record`` (``.npz``)
when the peer stops, with the count of expired commands and the peer's own largest stall
(``loop_max_gap``).

The stand-in shares the host's cores, which the real driver (on its own real-time PC) does
not: when the stand-in itself is late to read, a command waited in its socket for a time that
is the stand-in's, not the sender's. So a command's age is judged when it can first have
arrived, the end of the stand-in's previous read (``read_floor``; on time, that is at most one
turn, 0.5 ms, before the read): it is expired when it was older than ``expire`` already then.
A command that was fresh then but old when read is taken and counted in ``late_reads`` (the
stand-in's lateness, with ``loop_max_gap``), and each command records its ``read_floor``
beside its read time (``received``), so that pauses of the stream can be bounded from below
(``arrival_gaps``).

:meth:`PandaLcmPeer.stop` (safe from a signal handler) ends :meth:`PandaLcmPeer.run` at its next
tick. A signal that lands while LCM is reading makes ``handle_timeout`` fail once (EINTR); the
peer reads again, and only :data:`MAX_READ_FAILURES` failures in a row end it with an error.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cell.panda import (
    PANDA_COMMAND_PERIOD,
    PANDA_CONTROL_MODE_POSITION,
    PANDA_DRIVER_EXPIRE,
    PANDA_READY_Q,
)
from station.errors import StationError
from station.hardware.panda_lcm import wall_utime
from station.hardware.realtime import DEFAULT_REALTIME_PRIORITY, request_realtime

__all__ = ["MAX_READ_FAILURES", "PandaLcmPeer", "PandaPeerConfig", "PandaPeerLcmError",
           "PandaProtocolError", "arrival_gaps", "record_summary"]

_log = logging.getLogger(__name__)

MAX_READ_FAILURES = 50
"""LCM reads failing in a row (each one tick apart) before the peer gives up: one failure is a
signal interrupting the read; this many is a broken socket."""


class PandaProtocolError(StationError):
    """A command the real driver would throw on (wrong mode or sizes)."""


class PandaPeerLcmError(StationError):
    """The peer's LCM socket kept failing (:data:`MAX_READ_FAILURES` reads in a row)."""


@dataclass(frozen=True)
class PandaPeerConfig:
    lcm_url: str
    command_channel: str = "PANDA_COMMAND"
    status_channel: str = "PANDA_STATUS"
    initial_q: tuple[float, ...] = PANDA_READY_Q
    lag: float = 0.005
    """[s] time constant of the arm following its command."""
    expire: float = PANDA_DRIVER_EXPIRE
    drop_status_after: float | None = None
    stop_after: float | None = None
    latency: float = 0.0
    duration: float | None = None
    """[s] run this long, then stop (None: until stopped)."""
    record: Path | None = None
    realtime_priority: int = DEFAULT_REALTIME_PRIORITY
    """``SCHED_FIFO`` priority asked for (``station.hardware.realtime``; the real driver runs on a
    real-time kernel); 0: none."""


def arrival_gaps(record) -> np.ndarray:
    """Lower bounds [s] of the pauses between consecutive commands as they arrived at the
    stand-in (``record``: its ``.npz`` contents): command k+1 arrived after its ``read_floor``,
    command k before it was read, so their gap is at least the difference (0 within one read).
    With the stand-in on time the bound is within one turn of the gap; a stall of the stand-in
    itself does not show as a pause of the stream."""
    floor, received = np.asarray(record["read_floor"]), np.asarray(record["received"])
    if len(received) < 2:
        return np.zeros(0)
    return np.maximum(floor[1:] - received[:-1], 0.0)


def record_summary(record) -> str:
    """One line on what the stand-in saw (``record``: its ``.npz`` contents)."""
    return (f"stand-in: {len(record['q'])} commands taken, {int(record['expired'])} expired, "
            f"{int(record['late_reads'])} read late by the stand-in itself, its largest stall "
            f"{float(record['loop_max_gap']) * 1e3:.1f} ms")


class PandaLcmPeer:
    def __init__(self, config: PandaPeerConfig) -> None:
        import lcm
        from drake import lcmt_panda_command, lcmt_panda_status

        # Imported here, not at the first tick: importing them took the loop's first turn
        # 10-18 ms (measured).
        self._command_type, self._status_type = lcmt_panda_command, lcmt_panda_status
        self.config = config
        self._lcm = lcm.LCM(config.lcm_url)
        self.q = np.array(config.initial_q, dtype=float)
        self.v = np.zeros_like(self.q)
        self.q_command = self.q.copy()
        self.received: list[tuple[float, float, int, np.ndarray]] = []
        """Per command taken: read_floor and read time (monotonic [s]), utime, q."""
        self.expired = 0
        self.late_reads = 0
        self._floor = time.monotonic()
        self._floor_utime = wall_utime()
        self._pending: deque = deque()
        self._stopping = False
        self._read_failures = 0
        self.loop_max_gap = 0.0
        """[s] the longest time between two turns of :meth:`run`'s loop: how late the stand-in
        itself was, one part of any gap in ``received`` (the sender's lateness is the other)."""
        subscription = self._lcm.subscribe(config.command_channel, self._on_command)
        subscription.set_queue_capacity(100_000)

    def stop(self) -> None:
        """End :meth:`run` at its next tick (only sets a flag: safe from a signal handler)."""
        self._stopping = True

    def _handle(self) -> None:
        try:
            while self._lcm.handle_timeout(0) > 0:
                pass
            self._floor, self._floor_utime = time.monotonic(), wall_utime()
        except OSError as error:  # pylcm reports EINTR (a signal during the read) this way
            self._read_failures += 1
            if self._read_failures >= MAX_READ_FAILURES:
                raise PandaPeerLcmError(
                    f"LCM on {self.config.lcm_url} failed {self._read_failures} reads in a row "
                    f"({error}): check the network interface and the URL") from error
            _log.debug("peer: LCM read failed (%s); reading again", error)
            return
        self._read_failures = 0

    def _on_command(self, channel: str, data: bytes) -> None:
        msg = self._command_type.decode(data)
        if (msg.control_mode_expected != PANDA_CONTROL_MODE_POSITION
                or msg.num_joint_position != 7 or msg.num_joint_velocity != 0
                or msg.num_joint_torque != 0):
            raise PandaProtocolError(
                f"command with control_mode_expected {msg.control_mode_expected}, "
                f"{msg.num_joint_position} positions, {msg.num_joint_velocity} velocities, "
                f"{msg.num_joint_torque} torques: the driver's position mode throws on this")
        now, expire = wall_utime(), self.config.expire * 1e6
        if self._floor_utime - msg.utime > expire or msg.utime - now > expire:
            self.expired += 1  # old already when it can first have arrived (module docstring)
            return
        if now - msg.utime > expire:
            self.late_reads += 1
        q = np.array(msg.joint_position, dtype=float)
        self.received.append((self._floor, time.monotonic(), int(msg.utime), q))
        self.q_command = q

    def _status(self, now_utime: int):
        msg = self._status_type()
        msg.utime, msg.robot_utime = now_utime, now_utime
        msg.num_joints = 7
        msg.joint_position = self.q.tolist()
        msg.joint_position_desired = self.q_command.tolist()
        msg.joint_velocity = self.v.tolist()
        msg.joint_velocity_desired = [0.0] * 7
        msg.joint_acceleration_desired = [0.0] * 7
        msg.joint_torque = [0.0] * 7
        msg.joint_torque_desired = [0.0] * 7
        msg.joint_torque_external = [0.0] * 7
        msg.control_mode = PANDA_CONTROL_MODE_POSITION
        msg.robot_mode = msg.kMove
        msg.control_command_success_rate = 1.0
        return msg

    def run(self) -> None:
        """Tick at 1 kHz until :meth:`stop`, ``duration``, ``stop_after`` or
        KeyboardInterrupt; the record is written in every case."""
        config, dt = self.config, PANDA_COMMAND_PERIOD
        request_realtime(config.realtime_priority, "the Panda driver stand-in")
        start = time.monotonic()
        next_tick, last_step = start, start
        try:
            last_turn = start
            while not self._stopping:
                now = time.monotonic()
                self.loop_max_gap, last_turn = max(self.loop_max_gap, now - last_turn), now
                elapsed = now - start
                if config.duration is not None and elapsed >= config.duration:
                    break
                if config.stop_after is not None and elapsed >= config.stop_after:
                    _log.warning("peer: stopped answering at %.2f s (as asked)", elapsed)
                    break
                self._handle()
                if now >= next_tick:
                    # The lag over the wall time since the last step (a late loop does not slow
                    # the simulated arm down).
                    step = max(now - last_step, 1e-6)
                    alpha = 1.0 - np.exp(-step / max(config.lag, 1e-9))
                    q_before = self.q.copy()
                    self.q = self.q + alpha * (self.q_command - self.q)
                    self.v = (self.q - q_before) / step
                    last_step = now
                    silent = (config.drop_status_after is not None
                              and elapsed >= config.drop_status_after)
                    if not silent:
                        self._pending.append((now + config.latency,
                                              self._status(wall_utime()).encode()))
                    next_tick += dt
                while self._pending and self._pending[0][0] <= now:
                    self._lcm.publish(config.status_channel, self._pending.popleft()[1])
                time.sleep(max(0.0, min(next_tick - time.monotonic(), 5e-4)))
        except KeyboardInterrupt:
            pass
        finally:
            self.save()

    def save(self) -> None:
        if self.config.record is None:
            return
        read_floor = np.array([r[0] for r in self.received])
        received = np.array([r[1] for r in self.received])
        utime = np.array([r[2] for r in self.received], dtype=np.int64)
        q = np.array([r[3] for r in self.received]).reshape(-1, 7)
        self.config.record.parent.mkdir(parents=True, exist_ok=True)
        np.savez(self.config.record, received=received, read_floor=read_floor, utime=utime,
                 q=q, expired=self.expired, late_reads=self.late_reads,
                 loop_max_gap=self.loop_max_gap)
        _log.info("peer: %d commands recorded in %s (%d expired, %d read late by the peer, "
                  "its largest stall %.1f ms)", len(q), self.config.record, self.expired,
                  self.late_reads, self.loop_max_gap * 1e3)
