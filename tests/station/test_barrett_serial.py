"""The BH8-262 over its serial line against a stand-in hand on a pseudo-terminal: the protocol
(echo, answer, prompt; motions prompt when they end), the counts conversions, wake / close to a
stall / open / move, the same hand.state as the CAN driver, a mute hand is a timeout."""

from __future__ import annotations

import contextlib
import os
import time

import numpy as np
import pytest

from cell.barrett import PROXIMAL_MAX, SERIAL_FINGER_COUNTS, SERIAL_SPREAD_COUNTS, SPREAD_MAX
from station.hardware.barrett_can import BarrettTimeoutError
from station.hardware.barrett_serial import (
    BarrettSerialConfig,
    BarrettSerialError,
    BarrettSerialHand,
    serial_counts_to_rad,
    serial_rad_to_counts,
)
from station.ports import HandMode, hand_command
from station.standins.barrett_serial_peer import (
    BarrettSerialPeer,
    BarrettSerialPeerConfig,
    open_pty,
)


@contextlib.contextmanager
def _hand(timeout=1.0, **peer):
    master, device = open_pty()
    stand_in = BarrettSerialPeer(master, BarrettSerialPeerConfig(**peer)).start()
    hand = BarrettSerialHand(BarrettSerialConfig(device, timeout=timeout, init_timeout=2.0))
    try:
        yield hand, stand_in
    finally:
        hand.close()
        stand_in.stop()
        os.close(master)


def _until_done(hand, timeout=10.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        state = hand.state()
        if all(state.done):
            return state
        time.sleep(0.02)
    raise AssertionError("the motion did not end")


def test_counts_match_the_published_ranges():
    assert serial_counts_to_rad("finger1", SERIAL_FINGER_COUNTS) == pytest.approx(PROXIMAL_MAX)
    assert serial_counts_to_rad("spread", SERIAL_SPREAD_COUNTS) == pytest.approx(SPREAD_MAX)
    assert serial_rad_to_counts("finger2", 1.22) == round(1.22 / PROXIMAL_MAX * 17_800)
    assert serial_rad_to_counts("finger3", 9.0) == SERIAL_FINGER_COUNTS  # clipped to the range


def test_wake_close_to_a_stall_open_and_move():
    with _hand(object_at=1.3) as (hand, stand_in):
        hand.wake()
        assert stand_in.commands[0] == "HI"
        hand.command(hand_command((HandMode.STOP, HandMode.CLOSE, HandMode.CLOSE,
                                   HandMode.CLOSE)))
        moving = hand.state()
        assert not all(moving.done)  # the hand prompts only when the fingers have stopped
        state = _until_done(hand)
        np.testing.assert_allclose(state.grasp_q[1:4], 1.3, atol=2e-3)  # proximal
        assert state.stalled[1:] == (True, True, True) and state.breakaway == (True,) * 3
        assert "GC" in stand_in.commands  # the three fingers in one command
        hand.command(hand_command(HandMode.OPEN))
        state = _until_done(hand)
        np.testing.assert_allclose(state.grasp_q[1:4], 0.0, atol=1e-3)
        assert not any(state.stalled) and not any(state.breakaway)
        hand.command(hand_command(HandMode.MOVE, (0.8, 0.5, 0.6, 0.5)))
        state = _until_done(hand)
        np.testing.assert_allclose(state.grasp_q[:4], (0.8, 0.5, 0.6, 0.5), atol=2e-3)
        assert {"SM " + str(serial_rad_to_counts("spread", 0.8)), "2M "
                + str(serial_rad_to_counts("finger2", 0.6))} <= set(stand_in.commands)


def test_an_error_answer_and_a_mute_hand_are_typed_errors():
    with _hand() as (hand, _):
        with pytest.raises(BarrettSerialError, match="ERR 1"):
            hand._exchange("XYZ")
    with _hand(timeout=0.3, mute=True) as (hand, _):
        start = time.monotonic()
        with pytest.raises(BarrettTimeoutError, match="did not answer 'HI'"):
            hand.wake()
        assert time.monotonic() - start < 3.0
