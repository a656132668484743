"""A stand-in BH8-262 on a serial line's other end (a pseudo-terminal's master side), for dry
runs and tests of ``station.hardware.barrett_serial``: it echoes each command, answers, and prompts;
a motion takes the time its motors need at ``speed`` and prompts when it has ended; closing
fingers stop at ``object_at`` (the proximal angle where they meet an object) when given."""

from __future__ import annotations

import logging
import os
import threading
import time
from dataclasses import dataclass

from cell.barrett import HAND_MOTORS, PROXIMAL_MAX, SERIAL_MOTOR_PREFIX, SERIAL_PROMPT, SPREAD_MAX
from station.hardware.barrett_serial import serial_counts_to_rad, serial_rad_to_counts

__all__ = ["BarrettSerialPeer", "BarrettSerialPeerConfig", "open_pty"]

_log = logging.getLogger(__name__)
_BY_PREFIX = {prefix: motor for motor, prefix in SERIAL_MOTOR_PREFIX.items()}


@dataclass(frozen=True)
class BarrettSerialPeerConfig:
    speed: float = 2.0
    """[rad/s] of every motor."""
    object_at: float | None = None
    """[rad] proximal angle where closing fingers meet an object (None: no object)."""
    home_time: float = 0.3
    """[s] HI takes."""
    mute: bool = False
    """Answer nothing."""


def open_pty() -> tuple[int, str]:
    """(master fd, slave device path) of a new pseudo-terminal in raw mode."""
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    return master, os.ttyname(slave)


class BarrettSerialPeer:
    """Serves the protocol on ``fd`` in a thread (:meth:`start`, :meth:`stop`)."""

    def __init__(self, fd: int, config: BarrettSerialPeerConfig = BarrettSerialPeerConfig()):
        self.fd, self.config = fd, config
        self.angles = dict.fromkeys(HAND_MOTORS, 0.0)
        self.commands: list[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="bh8-262", daemon=True)

    def start(self) -> BarrettSerialPeer:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)

    def _send(self, text: str) -> None:
        os.write(self.fd, text.encode("ascii"))

    def _serve(self) -> None:
        import select

        buffer = ""
        while not self._stop.is_set():
            ready, _, _ = select.select([self.fd], [], [], 0.05)
            if not ready:
                continue
            try:
                buffer += os.read(self.fd, 256).decode("ascii", errors="replace")
            except OSError:
                return
            while "\r" in buffer:
                line, buffer = buffer.split("\r", 1)
                line = line.strip()
                if line:
                    self._handle(line)

    def _handle(self, line: str) -> None:
        self.commands.append(line)
        if self.config.mute:
            return
        self._send(line + "\r\n")
        answer = self._execute(line)
        self._send((answer + "\r\n" if answer else "") + SERIAL_PROMPT)

    def _motors(self, line: str) -> tuple[tuple[str, ...], str]:
        if line[:1] == "G":
            return ("finger1", "finger2", "finger3"), line[1:]
        if line[:1] in _BY_PREFIX:
            return (_BY_PREFIX[line[0]],), line[1:]
        return HAND_MOTORS, line

    def _move(self, goals: dict[str, float]) -> None:
        distance = max((abs(goals[m] - self.angles[m]) for m in goals), default=0.0)
        time.sleep(distance / self.config.speed)
        self.angles.update(goals)

    def _execute(self, line: str) -> str:
        motors, rest = self._motors(line)
        word, _, argument = rest.partition(" ")
        fingers = [m for m in motors if m != "spread"]
        if word == "HI":
            time.sleep(self.config.home_time)
            self.angles = dict.fromkeys(HAND_MOTORS, 0.0)
        elif word == "C":
            stop = PROXIMAL_MAX if self.config.object_at is None else self.config.object_at
            self._move({m: stop for m in fingers})
        elif word == "O":
            self._move(dict.fromkeys(fingers, 0.0))
        elif word == "M" and argument.strip().lstrip("-").isdigit():
            goals = {}
            for m in motors:
                full = SPREAD_MAX if m == "spread" else PROXIMAL_MAX
                goal = min(max(serial_counts_to_rad(m, int(argument)), 0.0), full)
                if m != "spread" and self.config.object_at is not None and \
                        goal > self.config.object_at >= self.angles[m]:
                    goal = self.config.object_at
                goals[m] = goal
            self._move(goals)
        elif word == "T":
            pass
        elif rest.strip() == "FGET P" and len(motors) == 1:
            return str(serial_rad_to_counts(motors[0], self.angles[motors[0]]))
        else:
            return "ERR 1"
        return ""
