"""Stand-in BH8-282 pucks on a ``python-can`` bus, for dry runs and tests
(``apps/barrett_can_sim.py`` runs them as a process of their own, e.g. on ``udp_multicast``,
which works across processes).

Each puck answers gets with the set form, takes sets of E, CMD (HI homes it to 0, MOVE goes to
E, CLOSE / OPEN to the ends), and moves its motor at ``speed`` [rad/s] of its joint; MODE reads
TRAP while moving and IDLE when done. A finger closing stops at ``object_at`` [rad] (an object
in the hand; None: nothing there), as a blocked finger stalls. ``mute`` answers nothing (the
host's timeout path)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

from cell.barrett import CAN_CMD, CAN_HOST_ID, CAN_MODE, CAN_PROPERTY, CAN_PUCK_IDS, PROXIMAL_MAX
from station.hardware.barrett_can import counts_to_rad, decode_property, frame_id, rad_to_counts

__all__ = ["BarrettCanPeer", "BarrettPeerConfig"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BarrettPeerConfig:
    interface: str = "udp_multicast"
    channel: str = "239.74.163.2"
    speed: float = 2.0
    """[rad/s] of every joint."""
    object_at: float | None = None
    """[rad] proximal angle where a closing finger meets an object."""
    mute: bool = False
    duration: float | None = None


class _Puck:
    def __init__(self, motor: str) -> None:
        self.motor, self.p, self.goal, self.mode = motor, 0.0, 0.0, CAN_MODE["IDLE"]
        self.endpoint = 0

    def step(self, dt: float, speed: float, object_at: float | None) -> None:
        if self.mode == CAN_MODE["IDLE"]:
            return
        goal = self.goal
        if object_at is not None and self.motor != "spread" and goal > object_at:
            goal = object_at  # blocked: the motor stalls there
        delta = goal - self.p
        if abs(delta) <= speed * dt:
            self.p, self.mode = goal, CAN_MODE["IDLE"]
        else:
            self.p += speed * dt * (1 if delta > 0 else -1)


class BarrettCanPeer:
    def __init__(self, config: BarrettPeerConfig) -> None:
        import can

        self.config = config
        self.bus = can.Bus(interface=config.interface, channel=config.channel,
                           receive_own_messages=False)
        self.pucks = {CAN_PUCK_IDS[m]: _Puck(m) for m in CAN_PUCK_IDS}
        self.messages = 0
        self._stopping = False

    def stop(self) -> None:
        """End :meth:`run` at its next step (only sets a flag: safe from a signal handler)."""
        self._stopping = True

    def _reply(self, puck: _Puck, prop_id: int) -> None:
        import can

        value = {CAN_PROPERTY["P"]: rad_to_counts(puck.motor, puck.p),
                 CAN_PROPERTY["MODE"]: puck.mode,
                 CAN_PROPERTY["E"]: puck.endpoint}.get(prop_id, 0)
        data = bytes([0x80 | prop_id, 0]) + int(value).to_bytes(4, "little", signed=True)
        self.bus.send(can.Message(arbitration_id=frame_id(CAN_PUCK_IDS[puck.motor],
                                                          CAN_HOST_ID),
                                  data=data, is_extended_id=False))

    def _handle(self, message) -> None:
        receiver = message.arbitration_id & 0x1F
        if message.arbitration_id >> 5 != CAN_HOST_ID or receiver not in self.pucks:
            return
        self.messages += 1
        puck = self.pucks[receiver]
        prop_id, value = decode_property(message.data)
        if value is None:
            if not self.config.mute:
                self._reply(puck, prop_id)
            return
        if prop_id == CAN_PROPERTY["E"]:
            puck.endpoint = value
        elif prop_id == CAN_PROPERTY["CMD"]:
            goal = {CAN_CMD["HI"]: 0.0, CAN_CMD["OPEN"]: 0.0,
                    CAN_CMD["CLOSE"]: PROXIMAL_MAX,
                    CAN_CMD["MOVE"]: counts_to_rad(puck.motor, puck.endpoint)}.get(value)
            if goal is not None:
                puck.goal, puck.mode = goal, CAN_MODE["TRAP"]
            elif value == CAN_CMD["TERM"]:
                puck.mode = CAN_MODE["IDLE"]

    def run(self) -> None:
        """Serve the pucks until :meth:`stop`, ``duration`` or KeyboardInterrupt; the bus is
        shut down in every case."""
        start = last = time.monotonic()
        try:
            while not self._stopping and (self.config.duration is None
                                          or time.monotonic() - start < self.config.duration):
                message = self.bus.recv(0.002)
                if message is not None:
                    self._handle(message)
                now = time.monotonic()
                for puck in self.pucks.values():
                    puck.step(now - last, self.config.speed, self.config.object_at)
                last = now
        except KeyboardInterrupt:
            pass
        finally:
            self.bus.shutdown()
