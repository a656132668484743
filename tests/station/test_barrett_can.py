"""The BH8-282 over CAN against stand-in pucks (``apps/barrett_can_sim.py``) in a process of
their own on python-can's ``udp_multicast`` bus: the frames and conversions of the protocol,
wake, move and close through ``hand.command``, a stalled close reported, a silent hand a
timeout."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from free_ports import multicast_group  # tests/free_ports.py (tests/ is on sys.path)

from cell.barrett import CAN_PUCK_IDS
from cell.paths import REPO_ROOT
from station.hardware.barrett_can import (
    BarrettCanConfig,
    BarrettCanHand,
    BarrettTimeoutError,
    counts_to_rad,
    decode_property,
    encode_get,
    encode_set,
    frame_id,
    rad_to_counts,
)
from station.ports import HandMode, hand_command

PEER = REPO_ROOT / "apps" / "barrett_can_sim.py"


def _channel(offset: int) -> str:
    """A CAN bus (multicast group) of its own for each call."""
    return multicast_group(74)


class _Pucks:
    def __init__(self, channel: str, *args: str):
        self.process = subprocess.Popen(
            [sys.executable, str(PEER), "--channel", channel, *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO_ROOT)
        assert "barrett_can_sim" in self.process.stdout.readline(), self.process.stderr.read()
        time.sleep(0.2)

    def stop(self) -> None:
        self.process.send_signal(signal.SIGTERM)
        _, err = self.process.communicate(timeout=30)
        assert self.process.returncode == 0, err


def test_protocol_frames_and_conversions():
    assert frame_id(0, 11) == 11 and frame_id(14, 0) == 14 << 5
    assert encode_get("P") == bytes([48])
    assert encode_set("E", -5) == bytes([0x80 | 52, 0]) + (-5).to_bytes(4, "little", signed=True)
    assert decode_property(encode_set("CMD", 19)) == (29, 19)
    assert decode_property(encode_get("MODE")) == (8, None)
    # The published ranges: finger 0-195 000 counts <-> 0-140 deg, spread 0-36 000 <-> 0-180.
    assert counts_to_rad("finger1", 195_000) == pytest.approx(np.radians(137.1), abs=0.01)
    assert counts_to_rad("spread", 36_000) == pytest.approx(np.pi, abs=0.02)
    assert counts_to_rad("finger2", rad_to_counts("finger2", 1.234)) == pytest.approx(1.234,
                                                                                       abs=1e-4)


def _hand(channel: str, timeout: float = 0.5) -> BarrettCanHand:
    return BarrettCanHand(BarrettCanConfig("udp_multicast", channel, timeout=timeout,
                                           init_timeout=5.0))


def _wait_done(hand, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        state = hand.state()
        if all(state.done):
            return state
        time.sleep(0.05)
    raise AssertionError(f"motion not done: {state}")


def test_wake_move_and_close_until_the_fingers_stall():
    channel = _channel(0)
    pucks = _Pucks(channel, "--object-at", "1.1", "--speed", "4.0")
    hand = _hand(channel)
    try:
        hand.wake()
        hand.command(hand_command(HandMode.MOVE, (0.5, 0.3, 0.3, 0.3)))
        state = _wait_done(hand)
        assert state.q[0] == pytest.approx(0.5, abs=1e-3) and state.q[1] == state.q[0]
        assert state.grasp_q[1:4] == pytest.approx((0.3,) * 3, abs=1e-3)
        assert not any(state.stalled)
        hand.command(hand_command((HandMode.STOP, HandMode.CLOSE, HandMode.CLOSE,
                                   HandMode.CLOSE)))
        state = _wait_done(hand)
        assert state.grasp_q[1:4] == pytest.approx((1.1,) * 3, abs=1e-3)
        assert state.stalled == (False, True, True, True)
        assert state.breakaway == (True, True, True)
        assert state.q[0] == pytest.approx(0.5, abs=1e-3)  # the spread held
        hand.command(hand_command(HandMode.OPEN))
        state = _wait_done(hand)
        assert state.grasp_q[1:4] == pytest.approx((0.0,) * 3, abs=1e-3)
    finally:
        hand.close()
        pucks.stop()


def test_a_hand_that_does_not_answer_is_a_timeout_error():
    channel = _channel(1)
    pucks = _Pucks(channel, "--mute")
    hand = _hand(channel, timeout=0.2)
    try:
        start = time.monotonic()
        with pytest.raises(BarrettTimeoutError, match=f"puck {CAN_PUCK_IDS['spread']}"):
            hand.wake()
        assert time.monotonic() - start < 2.0
    finally:
        hand.close()
        pucks.stop()
