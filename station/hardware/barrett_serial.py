"""The older BH8-262 over its serial line (ASCII over RS-232, ``pyserial``), behind the same
``hand.command`` / ``hand.state`` as the BH8-282's CAN driver (``station.hardware.barrett_can``) and
the twin's hand.

Protocol facts are in ``cell.barrett`` (``SERIAL_*``). A command is ``[prefix]CMD [args]\\r``
(prefix ``S``, ``1``-``3``, ``G`` for the three fingers); the hand echoes it, answers, and
prompts ``=> `` when it is ready again; an error answers ``ERR n``. A motion command (``HI``,
``C``, ``O``, ``M n``) prompts only when the motion has ended, and the hand reads nothing
meanwhile: so :meth:`BarrettSerialHand.command` queues the motions a ``hand.command`` needs and
sends the next one when the previous one's prompt arrives, which :meth:`state` polls without
blocking. While a motion runs, ``state`` reports the last measured angles with the moving motors
not done; once all have ended it reads each motor's position (``FGET P``).

As on the CAN driver: the distal angles are the TorqueSwitch's coupling of the proximal angle
(not measured), ``stalled`` = ended more than ``goal_tolerance`` from the goal, and breakaway
is reported for a finger that stalled while closing.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from cell.barrett import (
    DISTAL_COUPLING,
    HAND_MOTORS,
    PROXIMAL_MAX,
    SERIAL_BAUD,
    SERIAL_FINGER_COUNTS,
    SERIAL_MOTOR_PREFIX,
    SERIAL_PROMPT,
    SERIAL_SPREAD_COUNTS,
    SPREAD_MAX,
)
from station.errors import CellFaultError
from station.hardware.barrett_can import BarrettTimeoutError
from station.ports import HandMode, HandState

__all__ = ["BarrettSerialConfig", "BarrettSerialError", "BarrettSerialHand",
           "serial_counts_to_rad", "serial_rad_to_counts"]

_log = logging.getLogger(__name__)
FINGERS = ("finger1", "finger2", "finger3")


class BarrettSerialError(CellFaultError):
    """The hand answered ``ERR n`` (or something that is not an answer)."""


@dataclass(frozen=True)
class BarrettSerialConfig:
    port: str
    """A serial device (``/dev/ttyUSB0``) or any pyserial URL."""
    baud: int = SERIAL_BAUD
    timeout: float = 1.0
    """[s] an answer to a query has to arrive within (9600 baud: ~30 ms per query)."""
    init_timeout: float = 30.0
    """[s] for HI (the motors home)."""
    motion_timeout: float = 20.0
    """[s] a motion has to end within."""
    goal_tolerance: float = 0.05
    """[rad] a motion that ends further from its goal stalled."""


def _full(motor: str) -> tuple[int, float]:
    return ((SERIAL_SPREAD_COUNTS, SPREAD_MAX) if motor == "spread"
            else (SERIAL_FINGER_COUNTS, PROXIMAL_MAX))


def serial_counts_to_rad(motor: str, counts: int) -> float:
    full_counts, full_angle = _full(motor)
    return float(counts) * full_angle / full_counts


def serial_rad_to_counts(motor: str, angle: float) -> int:
    full_counts, full_angle = _full(motor)
    return int(round(float(np.clip(angle, 0.0, full_angle)) * full_counts / full_angle))


class BarrettSerialHand:
    """The BH8-262 (see the module docstring); ``port``: an open pyserial port (tests)."""

    def __init__(self, config: BarrettSerialConfig, port=None) -> None:
        self.config = config
        if port is None:
            import serial
            port = serial.serial_for_url(config.port, baudrate=config.baud, timeout=0)
        self.port = port
        self._buffer = ""
        self._queue: list[tuple[str, tuple[str, ...]]] = []
        self._pending: tuple[str, tuple[str, ...], float] | None = None
        self._goal = dict.fromkeys(HAND_MOTORS, 0.0)
        self._closing = dict.fromkeys(HAND_MOTORS, False)
        self._angles = dict.fromkeys(HAND_MOTORS, 0.0)

    def close(self) -> None:
        self.port.close()

    # -- the line --------------------------------------------------------------------------
    def _write(self, command: str) -> None:
        self.port.write((command + "\r").encode("ascii"))

    def _read(self) -> None:
        data = self.port.read(max(1, getattr(self.port, "in_waiting", 0) or 0))
        if data:
            self._buffer += data.decode("ascii", errors="replace")

    def _answer(self, command: str) -> str | None:
        """The answer to ``command`` once its prompt is in the buffer (taken out), else None."""
        end = self._buffer.find(SERIAL_PROMPT)
        if end < 0:
            return None
        text, self._buffer = self._buffer[:end], self._buffer[end + len(SERIAL_PROMPT):]
        lines = [line.strip() for line in text.replace("\r", "\n").split("\n") if line.strip()]
        if lines and lines[0] == command:
            lines = lines[1:]  # the echo
        answer = " ".join(lines)
        if answer.startswith("ERR"):
            raise BarrettSerialError(f"the BH8-262 answered {answer!r} to {command!r}")
        return answer

    def _exchange(self, command: str, timeout: float | None = None) -> str:
        self._wait_idle()
        self._write(command)
        deadline = time.monotonic() + (self.config.timeout if timeout is None else timeout)
        while True:
            self._read()
            answer = self._answer(command)
            if answer is not None:
                return answer
            if time.monotonic() > deadline:
                raise BarrettTimeoutError(
                    f"the BH8-262 did not answer {command!r} within "
                    f"{self.config.timeout if timeout is None else timeout:.1f} s on "
                    f"{self.config.port}: is it powered, on this port at {self.config.baud} "
                    "baud (and apps/barrett_serial_sim.py running, for a dry run)?")
            time.sleep(0.002)

    # -- motions ---------------------------------------------------------------------------
    def _poll(self) -> None:
        """Take the running motion's prompt if it came; start the next queued motion."""
        while self._pending is not None:
            command, motors, started = self._pending
            self._read()
            if self._answer(command) is None:
                if time.monotonic() - started > self.config.motion_timeout:
                    raise BarrettTimeoutError(f"the BH8-262's motion {command!r} did not end "
                                              f"within {self.config.motion_timeout:.0f} s")
                return
            self._pending = None
            self._start_next()

    def _start_next(self) -> None:
        if self._queue:
            command, motors = self._queue.pop(0)
            self._write(command)
            self._pending = (command, motors, time.monotonic())

    def _wait_idle(self) -> None:
        while self._pending is not None or self._queue:
            self._poll()
            if self._pending is not None:
                time.sleep(0.005)

    def wake(self) -> None:
        """HI: the motors home (wait for it); then the measured angles."""
        self._exchange("HI", self.config.init_timeout)
        self._goal = dict.fromkeys(HAND_MOTORS, 0.0)
        self._read_angles()
        _log.info("BH8-262 initialised on %s", self.config.port)

    def _motions(self, vector) -> list[tuple[str, tuple[str, ...]]]:
        values = [float(v) for v in vector]
        targets, modes = values[:4], [HandMode(int(round(m))) for m in values[4:]]
        actions: dict[str, tuple[str, str]] = {}
        for motor, target, mode in zip(HAND_MOTORS, targets, modes, strict=True):
            self._closing[motor] = False
            if mode == HandMode.MOVE:
                self._goal[motor] = float(np.clip(target, 0.0, _full(motor)[1]))
                actions[motor] = ("M", f"M {serial_rad_to_counts(motor, target)}")
            elif mode == HandMode.CLOSE and motor != "spread":
                self._goal[motor], self._closing[motor] = PROXIMAL_MAX, True
                actions[motor] = ("C", "C")
            elif mode == HandMode.OPEN and motor != "spread":
                self._goal[motor] = 0.0
                actions[motor] = ("O", "O")
            elif mode == HandMode.STOP:
                self._goal[motor] = self._angles[motor]
                actions[motor] = ("T", "T")
            # CLOSE / OPEN of the spread: it holds (it is not moving between commands)
        motions = []
        if "spread" in actions:
            motions.append((SERIAL_MOTOR_PREFIX["spread"] + actions["spread"][1], ("spread",)))
        fingers = [actions.get(f) for f in FINGERS]
        if all(a is not None for a in fingers) and len(set(fingers)) == 1:
            motions.append(("G" + fingers[0][1], FINGERS))  # the three together
        else:
            motions += [(SERIAL_MOTOR_PREFIX[f] + actions[f][1], (f,)) for f in FINGERS
                        if f in actions]
        return motions

    def command(self, vector) -> None:
        """Apply a ``hand.command`` vector (``station.ports.hand_command``): its motions are
        queued behind the one running (the hand takes no command during a motion)."""
        self._poll()
        self._queue = self._motions(vector)
        if self._pending is None:
            self._start_next()

    # -- the state -------------------------------------------------------------------------
    def _read_angles(self) -> None:
        for motor in HAND_MOTORS:
            answer = self._exchange(f"{SERIAL_MOTOR_PREFIX[motor]}FGET P")
            try:
                counts = int(answer.split()[-1])
            except (ValueError, IndexError) as error:
                raise BarrettSerialError(f"FGET P of {motor} answered {answer!r}") from error
            self._angles[motor] = serial_counts_to_rad(motor, counts)

    def motor_angles(self) -> dict[str, float]:
        self._wait_idle()
        self._read_angles()
        return dict(self._angles)

    def state(self) -> HandState:
        self._poll()
        moving = set()
        if self._pending is not None:
            moving.update(self._pending[1])
        for _, motors in self._queue:
            moving.update(motors)
        if not moving:
            self._read_angles()
        done = {m: m not in moving for m in HAND_MOTORS}
        angles = self._angles
        stalled = {m: done[m] and abs(angles[m] - self._goal[m]) > self.config.goal_tolerance
                   for m in HAND_MOTORS}
        prox = [angles[f] for f in FINGERS]
        q = (angles["spread"], angles["spread"], *prox, *(DISTAL_COUPLING * p for p in prox))
        breakaway = tuple(stalled[f] and self._closing[f] for f in FINGERS)
        return HandState(tuple(float(v) for v in q), tuple(stalled[m] for m in HAND_MOTORS),
                         breakaway, tuple(done[m] for m in HAND_MOTORS))
