"""The BH8-282 over CAN (its "pucks", one per motor), with ``python-can`` on any of its
interfaces (``socketcan``, ``pcan``, ``virtual``, ``udp_multicast``, ...): the same
``hand.command`` / ``hand.state`` as the twin's hand (``station.ports``).

Protocol facts are in ``cell.barrett`` (``CAN_*``). A host-to-puck frame has id
``(host << 5) | puck``; a property is set with ``[0x80 | id, 0, int32 LE]`` and read with
``[id]``, and the puck answers with the set form on id ``(puck << 5) | host``. A motor moves by
its endpoint ``E`` and ``CMD MOVE``, closes and opens with ``CMD CLOSE`` / ``CMD OPEN``; its
``MODE`` reads IDLE once the motion has ended, at its goal or stalled against a load.

``hand.state`` from the pucks: the spread and the three proximal angles from the motor counts
(``counts * 2 pi / CTS / ratio``); the distal angles are not measured by a BH8-282 motor, so they
are reported as the TorqueSwitch's coupling of the proximal angle (exact until breakaway);
``done`` = MODE IDLE; ``stalled`` = done more than ``goal_tolerance`` from the goal; breakaway
cannot be sensed from the counts alone and is reported for a finger that stalled while closing
(its proximal link is blocked, which is when the TorqueSwitch releases).
"""

from __future__ import annotations

import logging
import struct
import time
from dataclasses import dataclass

import numpy as np

from cell.barrett import (
    CAN_CMD,
    CAN_COUNTS_PER_TURN,
    CAN_FINGER_RATIO,
    CAN_HOST_ID,
    CAN_MODE,
    CAN_PROPERTY,
    CAN_PUCK_IDS,
    CAN_SPREAD_RATIO,
    DISTAL_COUPLING,
    HAND_MOTORS,
    PROXIMAL_MAX,
)
from station.errors import CellFaultError, StationError
from station.ports import HandMode, HandState

__all__ = ["BarrettCanConfig", "BarrettCanHand", "BarrettTimeoutError", "counts_to_rad",
           "decode_property", "encode_get", "encode_set", "frame_id", "rad_to_counts"]

_log = logging.getLogger(__name__)


class BarrettTimeoutError(CellFaultError):
    """A puck did not answer within the timeout: is the hand powered and on this CAN bus?"""


@dataclass(frozen=True)
class BarrettCanConfig:
    interface: str = "socketcan"
    channel: str = "can0"
    bitrate: int | None = None
    """[bit/s] where the interface needs it (pcan); None: the interface's (socketcan's is set
    with ``ip link``)."""
    timeout: float = 0.5
    """[s] for a puck's answer."""
    goal_tolerance: float = 0.02
    """[rad] a motor done further than this from its goal has stalled."""
    init_timeout: float = 20.0
    """[s] for HI (the hand homes every motor)."""


def frame_id(sender: int, receiver: int) -> int:
    return (sender << 5) | receiver


def encode_set(prop: str, value: int) -> bytes:
    return bytes([0x80 | CAN_PROPERTY[prop], 0]) + struct.pack("<i", int(value))


def encode_get(prop: str) -> bytes:
    return bytes([CAN_PROPERTY[prop]])


def decode_property(data: bytes) -> tuple[int, int | None]:
    """(property id, value) of a set-form frame; (id, None) of a get."""
    if len(data) == 1:
        return data[0] & 0x7F, None
    if len(data) < 6 or not data[0] & 0x80:
        raise StationError(f"not a puck property frame: {bytes(data).hex()}")
    return data[0] & 0x7F, struct.unpack("<i", bytes(data[2:6]))[0]


def _ratio(motor: str) -> float:
    return CAN_SPREAD_RATIO if motor == "spread" else CAN_FINGER_RATIO


def counts_to_rad(motor: str, counts: int) -> float:
    return float(counts) * 2.0 * np.pi / CAN_COUNTS_PER_TURN / _ratio(motor)


def rad_to_counts(motor: str, angle: float) -> int:
    return int(round(float(angle) * CAN_COUNTS_PER_TURN * _ratio(motor) / (2.0 * np.pi)))


class BarrettCanHand:
    def __init__(self, config: BarrettCanConfig, bus=None) -> None:
        import can

        self.config = config
        kwargs = {"interface": config.interface, "channel": config.channel}
        if config.bitrate is not None:
            kwargs["bitrate"] = config.bitrate
        self.bus = bus or can.Bus(**kwargs)
        self._goal = dict.fromkeys(HAND_MOTORS, 0.0)
        self._closing = dict.fromkeys(HAND_MOTORS, False)

    def close(self) -> None:
        self.bus.shutdown()

    # -- properties ------------------------------------------------------------------------
    def _send(self, puck: int, data: bytes) -> None:
        import can

        self.bus.send(can.Message(arbitration_id=frame_id(CAN_HOST_ID, puck), data=data,
                                  is_extended_id=False))

    def set(self, motor: str, prop: str, value: int) -> None:
        self._send(CAN_PUCK_IDS[motor], encode_set(prop, value))

    def get(self, motor: str, prop: str, timeout: float | None = None) -> int:
        puck = CAN_PUCK_IDS[motor]
        self._send(puck, encode_get(prop))
        deadline = time.monotonic() + (self.config.timeout if timeout is None else timeout)
        want = (frame_id(puck, CAN_HOST_ID), CAN_PROPERTY[prop])
        while (left := deadline - time.monotonic()) > 0:
            message = self.bus.recv(left)
            if message is None:
                break
            if message.arbitration_id != want[0] or len(message.data) < 6:
                continue
            prop_id, value = decode_property(message.data)
            if prop_id == want[1]:
                return int(value)
        raise BarrettTimeoutError(
            f"puck {puck} ({motor}) did not answer {prop} within "
            f"{self.config.timeout if timeout is None else timeout:.2f} s on "
            f"{self.config.interface}:{self.config.channel}: is the hand powered and on this "
            "bus (and apps/barrett_can_sim.py running, for a dry run)?")

    # -- the hand --------------------------------------------------------------------------
    def wake(self) -> None:
        """HI to every puck, then wait until each has homed (MODE IDLE at P ~ 0)."""
        for motor in HAND_MOTORS:
            self.set(motor, "CMD", CAN_CMD["HI"])
        deadline = time.monotonic() + self.config.init_timeout
        for motor in HAND_MOTORS:
            while self.get(motor, "MODE") != CAN_MODE["IDLE"]:
                if time.monotonic() > deadline:
                    raise BarrettTimeoutError(f"{motor} did not finish HI within "
                                              f"{self.config.init_timeout:.0f} s")
                time.sleep(0.05)
        self._goal = dict.fromkeys(HAND_MOTORS, 0.0)
        _log.info("BH8-282 initialised over %s:%s", self.config.interface,
                  self.config.channel)

    def command(self, vector) -> None:
        """Apply a ``hand.command`` vector (``station.ports.hand_command``)."""
        values = [float(v) for v in vector]
        targets, modes = values[:4], [HandMode(int(round(m))) for m in values[4:]]
        for motor, target, mode in zip(HAND_MOTORS, targets, modes, strict=True):
            self._closing[motor] = False
            if mode == HandMode.MOVE:
                self._goal[motor] = target
                self.set(motor, "E", rad_to_counts(motor, target))
                self.set(motor, "CMD", CAN_CMD["MOVE"])
            elif mode == HandMode.CLOSE and motor != "spread":
                self._goal[motor], self._closing[motor] = PROXIMAL_MAX, True
                self.set(motor, "CMD", CAN_CMD["CLOSE"])
            elif mode == HandMode.OPEN and motor != "spread":
                self._goal[motor] = 0.0
                self.set(motor, "CMD", CAN_CMD["OPEN"])
            else:  # STOP, and CLOSE / OPEN of the spread: hold where it is
                here = self.get(motor, "P")
                self._goal[motor] = counts_to_rad(motor, here)
                self.set(motor, "E", here)
                self.set(motor, "CMD", CAN_CMD["MOVE"])

    def motor_angles(self) -> dict[str, float]:
        return {m: counts_to_rad(m, self.get(m, "P")) for m in HAND_MOTORS}

    def state(self) -> HandState:
        # MODE before P: a motor seen done is at rest, so the position read after it is final.
        done = {m: self.get(m, "MODE") == CAN_MODE["IDLE"] for m in HAND_MOTORS}
        angles = self.motor_angles()
        stalled = {m: done[m] and abs(angles[m] - self._goal[m]) > self.config.goal_tolerance
                   for m in HAND_MOTORS}
        prox = [angles[f"finger{i}"] for i in (1, 2, 3)]
        q = (angles["spread"], angles["spread"], *prox, *(DISTAL_COUPLING * p for p in prox))
        breakaway = tuple(stalled[f"finger{i}"] and self._closing[f"finger{i}"]
                          for i in (1, 2, 3))
        return HandState(tuple(float(v) for v in q), tuple(stalled[m] for m in HAND_MOTORS),
                         breakaway, tuple(done[m] for m in HAND_MOTORS))
