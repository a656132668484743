"""``StationRunner`` over the real drivers: what the trial, calibration and the demo call, on the
Panda's LCM command process (``station.hardware.panda_lcm``); the hand and the camera join it when
they are connected (when absent, asking for them is a clear error).

Station time is the arm process's tick clock, so ``station.streaming.CommandStream`` plays a
checked trajectory sample by sample on it; :meth:`HardwareStationRunner.advance` waits on that
clock and raises the arm's fault (``PandaFaultError``) as soon as the watchdog sees one, so a
trial stops with the reason while the arm holds. A motion whose first sample is further than
the arm's ``start_tolerance`` from the measured position is refused before it is sent. A stop
replaces the samples not yet sent by a deceleration (:meth:`HardwareStationRunner.replace_samples`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from station.errors import CellFaultError, StationError
from station.hardware.panda_lcm import PandaLcmArm
from station.ports import HandState

__all__ = ["HardwareNotConnectedError", "HardwareStationRunner"]


class HardwareNotConnectedError(CellFaultError):
    """A part of the cell that this hardware station does not drive yet was asked for."""


class HardwareStationRunner:
    replace_lead: float = 0.05
    """[s] how far ahead of the arm's clock a stop's deceleration starts
    (``station.streaming.CommandStream``): the pipe to the sender, its reads every few ticks
    and the host's own pauses take a few ms; a stop that still comes late is refused by the
    sender, and the motion goes on as planned."""

    def __init__(self, arm: PandaLcmArm, hand=None, camera=None) -> None:
        self.arm, self.hand, self.camera = arm, hand, camera

    def close(self) -> None:
        """Stop commanding (the arm's driver holds the last command) and release the buses."""
        self.arm.stop()
        if self.hand is not None:
            self.hand.close()
        if self.camera is not None:
            self.camera.close()

    def __enter__(self) -> HardwareStationRunner:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def time(self) -> float:
        return self.arm.time

    def advance(self, duration: float) -> None:
        end = self.arm.time + duration
        while self.arm.time < end:
            self.arm.check()
            time.sleep(min(0.005, max(0.0, end - self.arm.time)))
        self.arm.check()

    def advance_until(self, done: Callable[[], bool], timeout: float,
                      check_period: float = 0.01) -> bool:
        end = self.arm.time + timeout
        while self.arm.time < end:
            self.arm.check()
            if done():
                return True
            self.advance(min(check_period, end - self.arm.time))
        return bool(done())

    def read(self, port_name: str) -> Any:
        status = self.arm.status
        values = {"panda.position_measured": status.q, "panda.velocity_estimated": status.v,
                  "panda.torque_measured": status.tau,
                  "panda.state_estimated": np.concatenate([status.q, status.v])}
        if port_name in values:
            return values[port_name]
        if self.camera is not None and port_name.startswith(f"{self.camera.name}."):
            return self.camera.read(port_name)
        if port_name.startswith("sim."):
            raise StationError(f"{port_name}: no sim.* port exists on hardware")
        raise HardwareNotConnectedError(f"{port_name}: this hardware station drives the Panda "
                                        "only (the BH8-282 and the RealSense are not connected "
                                        "yet)")

    def panda_q(self) -> np.ndarray:
        return self.arm.status.q.copy()

    def command_stream_stats(self) -> dict:
        """The Panda's command stream since its process started, for the trial log: commands
        sent, the largest gap between two sends [s], and the scheduling the OS granted."""
        return {"sent": self.arm.sent, "max_gap": self.arm.max_gap,
                "scheduling": self.arm.scheduling}

    def hand_state(self) -> HandState:
        if self.hand is None:
            raise HardwareNotConnectedError("hand.state: the BH8-282 driver is not connected")
        return self.hand.state()

    def command_arm(self, function: Callable[[float], np.ndarray]) -> None:
        """A hold (a constant ``function``); refused when it is off the measured position.
        Motions go through :meth:`command_samples` (``CommandStream`` uses it), since the
        sender process takes samples, not Python functions."""
        t = self.arm.time
        first = np.asarray(function(t), dtype=float)
        if not np.array_equal(first, np.asarray(function(t + 3600.0), dtype=float)):
            raise HardwareNotConnectedError("on hardware a motion is streamed as its checked "
                                            "samples: use station.streaming.CommandStream")
        self.arm.check_start(first)
        self.arm.hold(first)

    def command_samples(self, start_tick: int, samples: np.ndarray) -> None:
        """Stream ``samples`` (checked at the arm's period) from tick ``start_tick`` (or the
        tick the sender gets them, when later: ``PandaLcmArm.play``); refused
        (nothing sent) when the first is off the measured position."""
        self.arm.check_start(samples[0])
        self.arm.play(start_tick, samples)

    def replace_samples(self, index: int, samples: np.ndarray) -> bool:
        """Replace the samples of the motion streaming (the last :meth:`command_samples`)
        from ``samples[index]`` on by ``samples``: a stop's deceleration, checked after the
        samples before ``index``. False (nothing changed) when the sender had already sent
        sample ``index``."""
        return self.arm.replace(index, samples)

    def command_hand(self, command) -> None:
        if self.hand is None:
            raise HardwareNotConnectedError("hand.command: the BH8-282 driver is not connected")
        self.hand.command(command)
