"""A stop while a motion streams (``station.streaming.StreamStop``), on stand-in runners that
apply the command of every 1 ms tick and log it, as the twin's driver and the cell's sender
do: the stream decelerates along the motion's own path and holds; the record is exactly what
was sent, and it passes Franka's limits at 1 kHz; without a stop nothing changes. The
hardware runner's sender is stood in by its own splice (``with_replacement``): a stop it gets
too late leaves the motion as planned."""

from __future__ import annotations

import math

import numpy as np
import pytest
from on_path import distance_to_polyline  # tests/on_path.py (tests/ is on sys.path)

from cell.panda import PANDA_READY_Q
from motion import check_command_stream, time_joint_path
from motion.stopping import StopRampConfig, stop_along_path
from station.hardware.panda_lcm_diagram import StreamState, with_play, with_replacement
from station.streaming import CommandStream, StreamStop

DT = 1e-3
BLENDS = StopRampConfig().blends


def _tick(t: float) -> int:
    return int(round(t / DT))


class _TwinLike:
    """Station time, ``command_arm``; the command of each tick is applied for that tick and
    logged (``sent[k]``: tick k), the measured position follows it exactly."""

    def __init__(self, q0):
        self.time, self.function = 0.0, (lambda t, q=np.array(q0, float): q)
        self.sent: list[np.ndarray] = []

    def panda_q(self):
        return self._command(_tick(self.time))

    def command_arm(self, function):
        self.function = function

    def _command(self, k: int) -> np.ndarray:
        return np.array(self.function(k * DT))

    def advance(self, duration):
        end = self.time + duration
        for k in range(len(self.sent), _tick(end)):
            self.sent.append(self._command(k))
        self.time = end


class _SenderLike(_TwinLike):
    """A runner whose sender takes samples (``command_samples``) and replacements
    (``replace_samples``) as the cell's does, ``delay`` ticks after they are sent."""

    replace_lead = 0.02

    def __init__(self, q0, delay: int = 3):
        super().__init__(q0)
        self.state, self.delay = StreamState(0, np.array(q0, float)[None]), delay

    def _command(self, k: int) -> np.ndarray:
        s = self.state
        return s.samples[min(max(k - s.start, 0), len(s.samples) - 1)].copy()

    def command_samples(self, start_tick, samples):
        self.state = with_play(self.state, start_tick, samples)

    def replace_samples(self, index, samples) -> bool:
        self.advance(self.delay * DT)  # the pipe: the sender goes on meanwhile
        replaced = with_replacement(self.state, index, samples, len(self.sent))
        if replaced is not None:
            self.state = replaced
        return replaced is not None


def _trajectory(dq=(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)):
    q0 = np.array(PANDA_READY_Q)
    timed = time_joint_path(np.array([q0, q0 + np.asarray(dq)]))
    assert timed.success
    return timed.trajectory


def _stop_at(runner, t_request: float, blends=BLENDS):
    """A stop requested from station time ``t_request`` on, its ramp from ``motion``; the times
    it was read at and the ramps planned are kept."""
    reads, ramps = [], []

    def requested() -> bool:
        reads.append(runner.time)
        return runner.time >= t_request

    def ramp(sent, remaining, period):
        ramps.append(stop_along_path(sent, remaining, period, StopRampConfig(blends)))
        return ramps[-1].samples

    return StreamStop(requested, ramp), reads, ramps


def _recorded_is_sent(stream: CommandStream, runner) -> tuple[np.ndarray, np.ndarray]:
    t, Q = stream.arrays()
    np.testing.assert_array_equal(Q[:-1], np.array(runner.sent)[_tick(t[0]):])
    return t, Q


@pytest.mark.parametrize("runner_kind", [_TwinLike, _SenderLike])
def test_a_stopped_stream_comes_to_rest_on_its_path_within_the_limits_and_holds(runner_kind):
    trajectory = _trajectory()
    runner = runner_kind(PANDA_READY_Q)
    stream = CommandStream(runner)
    runner.advance(0.01)
    t_request = runner.time + 0.4 * trajectory.duration
    stop, reads, ramps = _stop_at(runner, t_request)
    assert stream.play(trajectory, settle_time=0.3, stop=stop) is True
    seen = min(t for t in reads if t >= t_request)  # the first read after the request
    assert seen - t_request <= stop.check_interval
    runner.advance(0.5)  # the arm holds
    t, Q = _recorded_is_sent(stream, runner)
    check = check_command_stream(t, Q)  # every command sent, within Franka's limits
    assert check.success, check.status
    _, samples = trajectory.sample(DT)
    assert distance_to_polyline(Q, samples).max() < 1e-6  # on the planned path
    moving = np.flatnonzero(np.any(np.diff(Q, axis=0) != 0.0, axis=1))
    at_rest = t[moving[-1] + 1]
    (ramp,) = ramps
    assert ramp.blend == BLENDS[0], ramp.status  # the shortest passes here
    lead = getattr(runner, "replace_lead", DT)
    assert at_rest - seen <= lead + ramp.blend + 1e-9  # within the blend after the request
    assert not np.allclose(Q[-1], trajectory.q_end, atol=0.1)  # short of the planned end
    held = Q[moving[-1] + 1:]
    np.testing.assert_array_equal(held, np.tile(Q[-1], (len(held), 1)))
    np.testing.assert_array_equal(stream.position, Q[-1])
    np.testing.assert_array_equal(runner.panda_q(), Q[-1])


@pytest.mark.parametrize("runner_kind", [_TwinLike, _SenderLike])
def test_without_a_stop_request_the_stream_is_unchanged(runner_kind):
    trajectory = _trajectory([0.3, -0.2, 0.0, 0.2, 0.0, 0.1, 0.0])
    records = []
    for stop in (None, StreamStop(lambda: False, lambda *a: pytest.fail("no ramp wanted"))):
        runner = runner_kind(PANDA_READY_Q)
        stream = CommandStream(runner)
        assert stream.play(trajectory, settle_time=0.123, stop=stop) is False
        records.append((_recorded_is_sent(stream, runner), runner.time))
    ((t0, Q0), end0), ((t1, Q1), end1) = records
    np.testing.assert_array_equal(t0, t1)
    np.testing.assert_array_equal(Q0, Q1)  # bit for bit
    assert _tick(end0) == _tick(end1)
    _, samples = trajectory.sample(DT)
    np.testing.assert_array_equal(Q0[:len(samples)], samples)


def test_a_stop_before_the_motion_sends_nothing_and_one_while_holding_ends_the_settling():
    trajectory = _trajectory([0.3, 0, 0, 0, 0, 0, 0])
    runner = _TwinLike(PANDA_READY_Q)
    stream = CommandStream(runner)
    assert stream.play(trajectory, 1.0, StreamStop(lambda: True, lambda *a: None)) is True
    assert runner.time == 0.0 and np.all(stream.arrays()[1] == PANDA_READY_Q)
    stop, _, ramps = _stop_at(runner, trajectory.duration + 0.2)
    assert stream.play(trajectory, settle_time=5.0, stop=stop) is True
    assert runner.time < trajectory.duration + 0.2 + stop.check_interval + 1e-9
    t, Q = _recorded_is_sent(stream, runner)
    np.testing.assert_array_equal(Q[-1], trajectory.q_end)  # the motion was whole
    assert ramps == []


@pytest.mark.parametrize("why", ["no ramp within the limits", "the sender was past the cut"])
def test_a_stop_that_cannot_decelerate_in_time_streams_the_motion_to_its_end(why):
    trajectory = _trajectory()
    if why == "no ramp within the limits":
        runner = _TwinLike(PANDA_READY_Q)
        stop = StreamStop(lambda: runner.time >= 0.3, lambda *a: None)
    else:  # the replacement reaches the sender 30 ms later than the 20 ms lead
        runner = _SenderLike(PANDA_READY_Q, delay=50)
        stop, _, _ = _stop_at(runner, 0.3)
    stream = CommandStream(runner)
    assert stream.play(trajectory, settle_time=0.3, stop=stop) is True  # no settling
    t, Q = _recorded_is_sent(stream, runner)
    _, samples = trajectory.sample(DT)
    np.testing.assert_array_equal(Q[:len(samples)], samples)
    assert math.isclose(runner.time, trajectory.duration, abs_tol=2 * DT)
    assert check_command_stream(t, Q).success
