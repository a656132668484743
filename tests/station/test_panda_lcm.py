"""The Panda over LCM against the stand-in driver (``apps/panda_lcm_sim.py``) as a process of
its own on loopback (``udpm://...?ttl=0``): the commands it receives are the checked 1 kHz
samples in order, the stream never pauses long, a silent status stops the motion in time, a
missing driver is a timeout, a start off the measured position sends nothing."""

from __future__ import annotations

import contextlib
import dataclasses
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from free_ports import lcm_url  # tests/free_ports.py (tests/ is on sys.path)

from cell.panda import PANDA_DRIVER_EXPIRE, PANDA_READY_Q
from cell.paths import REPO_ROOT
from station.hardware.panda_lcm import (
    PandaFaultError,
    PandaLcmArm,
    PandaLcmConfig,
    PandaTimeoutError,
    decode_status,
)
from station.standins.panda_lcm_peer import arrival_gaps, record_summary

PEER = REPO_ROOT / "apps" / "panda_lcm_sim.py"


def _url(offset: int = 0) -> str:
    """A bus of its own for each call (``offset`` names the call site only)."""
    return lcm_url()


class _Peer:
    def __init__(self, url: str, record, *args: str):
        self.process = subprocess.Popen(
            [sys.executable, str(PEER), "--lcm-url", url, "--record", str(record), *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO_ROOT)
        line = self.process.stdout.readline()
        assert "panda_lcm_sim" in line, self.process.stderr.read()
        self.record = record

    def stop(self) -> dict:
        self.process.send_signal(signal.SIGTERM)
        _, err = self.process.communicate(timeout=30)
        assert self.process.returncode == 0, err
        return dict(np.load(self.record))


@contextlib.contextmanager
def _streaming(url: str):
    """The arm connected on ``url`` and a command stream on its runner; stopped after."""
    from station.hardware.runner import HardwareStationRunner
    from station.streaming import CommandStream

    arm = PandaLcmArm(PandaLcmConfig(url))
    try:
        arm.start()
        runner = HardwareStationRunner(arm)
        yield arm, runner, CommandStream(runner)
    finally:
        arm.stop()


def _trajectory(q0, dq, duration=None):
    from motion import time_joint_path

    q0 = np.asarray(q0, float)
    result = time_joint_path(np.array([q0, q0 + dq]))
    assert result.success, result.status
    return result.trajectory


def test_the_status_message_decodes():
    """(The commands' position-mode fields are checked by the stand-in driver on every command
    it receives: a wrong one ends it with PandaProtocolError, which fails the streaming tests.)"""
    from station.standins.panda_lcm_peer import PandaLcmPeer, PandaPeerConfig
    peer = PandaLcmPeer(PandaPeerConfig("udpm://239.255.76.67:7699?ttl=0"))
    status = decode_status(peer._status(99).encode(), 1.0)
    assert status.utime == 99 and np.allclose(status.q, PANDA_READY_Q)


def test_the_sender_is_a_drake_diagram_of_drakes_panda_lcm_systems():
    """The sender process runs this diagram: Drake's LCM interface, status receiver and command
    sender; the measured ports are the twin's ``panda.*`` names; no ``sim.`` port and no free
    command input (only checked samples reach the command sender)."""
    from pydrake.lcm import DrakeLcm

    from station.hardware.panda_lcm_diagram import MakePandaLcmDiagram
    from station.ports import STATION_PORTS

    class _Tap:
        latest, error = None, None

    station = MakePandaLcmDiagram(PandaLcmConfig("memq://"), DrakeLcm("memq://"), _Tap())
    kinds = {type(s).__name__ for s in station.diagram.GetSystems()}
    assert {"LcmInterfaceSystem", "LcmSubscriberSystem", "PandaStatusReceiver",
            "PandaCommandSender", "LcmPublisherSystem", "CheckedStreamPlayer"} <= kinds
    diagram = station.diagram
    outputs = {diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())}
    twin = {p.name for p in STATION_PORTS if p.direction == "out"}
    assert outputs == {"panda.position_measured", "panda.velocity_estimated",
                       "panda.torque_measured", "panda.torque_external"} and outputs <= twin
    assert diagram.num_input_ports() == 0
    from pydrake.manipulation import PandaControlMode

    from cell.panda import PANDA_CONTROL_MODE_POSITION
    assert PandaControlMode.kPosition == PANDA_CONTROL_MODE_POSITION


def test_no_driver_is_a_timeout_and_nothing_is_sent():
    arm = PandaLcmArm(PandaLcmConfig(_url(1), connect_timeout=0.3))
    with pytest.raises(PandaTimeoutError, match="panda_lcm_sim"):
        arm.start()
    assert arm.sent == 0


@pytest.mark.realtime
def test_a_checked_motion_reaches_the_driver_sample_by_sample(tmp_path):
    from motion import check_command_stream

    url = _url(2)
    # The lab runs the driver with --expire_sec=0.05: every command's utime (the diagram's
    # context time, which runs on the wall clock) is that fresh when it arrives.
    peer = _Peer(url, tmp_path / "commands.npz", "--expire", "0.05")
    try:
        with _streaming(url) as (arm, runner, stream):
            # What the OS granted the command process (SCHED_FIFO where allowed).
            assert re.fullmatch(r"SCHED_FIFO \d+|nice -\d+|normal", arm.scheduling)
            start = runner.panda_q()
            trajectory = _trajectory(start, np.array([0.3, -0.2, 0.0, 0.2, 0.0, 0.1, 0.0]))
            result = stream.follow(trajectory, settle_time=0.2, tolerance=0.01)
            assert result.success, result.status
            with pytest.raises(PandaFaultError, match="from the planned start"):
                arm.check_start(start)  # the arm is now at the trajectory's end
    finally:
        record = peer.stop()
    assert record["expired"] == 0, record_summary(record)
    Q = record["q"]
    _, samples = trajectory.sample(1e-3)
    # The motion is in the received stream as one contiguous run of its samples, in order.
    first = int(np.flatnonzero(np.all(np.isclose(Q, samples[1]), axis=1))[0]) - 1
    np.testing.assert_allclose(Q[first:first + len(samples)], samples, atol=1e-12)
    check = check_command_stream(np.arange(len(Q)) * 1e-3, Q)
    assert check.success, check.status
    # No pause the driver would hold on (its --expire_sec, 0.05 here), as the sender measured
    # it and as the commands arrived (bounded below: the stand-in's own stalls are not the
    # stream's). The 20 ms target is a figure of the machine (the hypervisor here stalls
    # real-time processes 10-20 ms at times): benchmarks/bench_panda_stream.py measures it.
    assert arm.max_gap < 0.05, f"the stream paused {arm.max_gap * 1e3:.1f} ms"
    assert arrival_gaps(record).max() < 0.05, record_summary(record)


@pytest.mark.realtime
def test_a_silent_status_stops_the_motion_within_150_ms(tmp_path):
    url = _url(3)
    peer = _Peer(url, tmp_path / "commands.npz", "--drop-status-after", "1.0")
    try:
        with _streaming(url) as (arm, runner, stream):
            trajectory = _trajectory(runner.panda_q(), np.array([1.0, 0, 0, 0, 0, 0, 0]))
            assert trajectory.duration > 1.0
            with pytest.raises(PandaFaultError, match="silent"):
                stream.play(trajectory, settle_time=0.0)
            assert arm.fault_time - arm.status.received <= 0.15
            time.sleep(0.2)  # the sender keeps sending the hold
            with pytest.raises(PandaFaultError):
                arm.play(0, np.zeros((2, 7)))  # refused after a fault
    finally:
        record = peer.stop()
    received, Q = record["received"], record["q"]
    after = received > arm.fault_time + 0.005
    assert after.sum() > 50
    held = Q[after]
    np.testing.assert_array_equal(held, np.repeat(held[:1], len(held), axis=0))
    assert np.abs(held[0] - arm.status.q).max() < 1e-12  # the last measured position


@pytest.mark.realtime
def test_move_arm_plans_from_the_measured_position_and_arrives(tmp_path):
    """apps/move_arm.py --hardware against the stand-in driver, which starts off the ready
    pose: planned, timed, checked, streamed, arrived; the stream within Franka's limits."""
    import importlib.util

    from motion import check_command_stream

    url = _url(4)
    start = np.array(PANDA_READY_Q) + np.array([0.4, 0.2, 0.0, 0.3, 0.0, -0.2, 0.0])
    peer = _Peer(url, tmp_path / "commands.npz", "--initial-q", *map(str, start))
    spec = importlib.util.spec_from_file_location("move_arm", REPO_ROOT / "apps" / "move_arm.py")
    app = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(app)
    try:
        code = app.main(["--hardware", "--scenario", "hardware_dryrun", "--lcm-url", url,
                         "--to", "ready"])
    finally:
        record = peer.stop()
    assert code == 0
    Q = record["q"]
    np.testing.assert_allclose(Q[0], start, atol=1e-9)      # it held the measured start
    np.testing.assert_allclose(Q[-1], PANDA_READY_Q, atol=1e-9)
    check = check_command_stream(np.arange(len(Q)) * 1e-3, Q)
    assert check.success, (check.status, record_summary(record))
    assert arrival_gaps(record).max() < PANDA_DRIVER_EXPIRE, record_summary(record)


def test_move_arm_refuses_an_in_process_lcm_url(capsys):
    import importlib.util

    spec = importlib.util.spec_from_file_location("move_arm", REPO_ROOT / "apps" / "move_arm.py")
    app = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(app)
    assert app.main(["--hardware", "--to", "ready"]) == 2  # the default scenario: memq://
    assert "in-process only" in capsys.readouterr().err
    assert app.main(["--to", "0.1", "0.2"]) == 2
    assert "7 joint positions" in capsys.readouterr().err


@pytest.mark.realtime
def test_an_arm_that_does_not_follow_stops_the_motion(tmp_path):
    """A sluggish arm (0.5 s lag): its measured position falls > 0.05 rad behind the command
    the driver reports tracking, and the watchdog stops the motion."""
    url = _url(5)
    peer = _Peer(url, tmp_path / "commands.npz", "--lag", "0.5")
    try:
        with _streaming(url) as (_, runner, stream):
            trajectory = _trajectory(runner.panda_q(), np.array([1.0, 0, 0, 0, 0, 0, 0]))
            with pytest.raises(PandaFaultError, match="from the command"):
                stream.play(trajectory, settle_time=0.0)
    finally:
        peer.stop()


class _FakeTap:
    def __init__(self, q, q_desired=None, age=0.0, error=None):
        from station.hardware.panda_lcm import PandaStatus

        q = np.asarray(q, float)
        desired = q if q_desired is None else np.asarray(q_desired, float)
        self.latest = PandaStatus(q, np.zeros(7), np.zeros(7), desired, 0, 1, 2, 0.0)
        self.age, self.error = age, error


def _player_verdict(tap, lag=0.0, moving=True):
    """One tick of the player alone, its context ``lag`` behind the wall clock."""
    from pydrake.systems.analysis import Simulator

    from station.hardware.panda_lcm_diagram import CheckedStreamPlayer, StreamState

    player = CheckedStreamPlayer(PandaLcmConfig("memq://"), tap)
    simulator = Simulator(player)
    context = simulator.get_mutable_context()
    t = round((time.time() - lag) / 1e-3) * 1e-3
    context.SetTime(t)
    samples = np.array(PANDA_READY_Q)[None] + np.linspace(0, 0.01, 20)[:, None]
    player.set_stream(context, StreamState(player.tick(t), samples, moving))
    tap.latest = dataclasses.replace(tap.latest, received=time.monotonic() - tap.age)
    simulator.Initialize()
    simulator.AdvanceTo(t + 2.5e-3)
    return player.fault, player.get_output_port().Eval(context)


def test_the_watchdog_rules_of_the_player():
    """Each rule on its own: silent status, tracking error, a process behind the wall clock
    (only while moving), an undecodable status; a fault holds the last measured position."""
    q = np.array(PANDA_READY_Q)
    fault, command = _player_verdict(_FakeTap(q))
    assert fault is None and np.abs(command - q).max() > 0  # streaming the samples
    fault, command = _player_verdict(_FakeTap(q + 0.02, age=0.2))
    assert "silent" in fault
    np.testing.assert_array_equal(command, q + 0.02)  # the last measured position, held
    fault, _ = _player_verdict(_FakeTap(q + 0.08, q_desired=q))
    assert "from the command" in fault
    assert "behind the wall clock" in _player_verdict(_FakeTap(q), lag=0.3)[0]
    assert _player_verdict(_FakeTap(q), lag=0.3, moving=False)[0] is None  # holding
    assert "bad PANDA_STATUS" in _player_verdict(_FakeTap(q, error="7 joints"))[0]


class _FailingReads:
    """The peer's LCM with reads that fail as pylcm's do when a signal interrupts them
    (``OSError``) on the calls in ``fail_on`` (1-based; "all": every call), and that ask the
    peer to stop on call ``stop_on``."""

    def __init__(self, peer, fail_on, stop_on=None):
        self.peer, self.real, self.fail_on, self.stop_on = peer, peer._lcm, fail_on, stop_on
        self.calls = 0

    def handle_timeout(self, timeout_ms):
        self.calls += 1
        if self.calls == self.stop_on:
            self.peer.stop()
        if self.fail_on == "all" or self.calls in self.fail_on:
            raise OSError("lcm_handle_timeout() returned -1")
        return 0

    def publish(self, channel, data):
        self.real.publish(channel, data)


def test_an_interrupted_lcm_read_is_read_again_and_stop_ends_the_run_with_its_record(tmp_path):
    from station.standins.panda_lcm_peer import PandaLcmPeer, PandaPeerConfig

    record = tmp_path / "commands.npz"
    peer = PandaLcmPeer(PandaPeerConfig("memq://", record=record, realtime_priority=0))
    # A read interrupted on its own (the signal was something else) and one as stop() is
    # asked (SIGTERM landing in the read): the peer goes on, then ends cleanly.
    peer._lcm = reads = _FailingReads(peer, fail_on={2, 6}, stop_on=6)
    peer.run()
    assert reads.calls == 6
    assert set(np.load(record)) >= {"received", "read_floor", "utime", "q", "expired",
                                    "late_reads", "loop_max_gap"}


def _command(utime: int) -> bytes:
    from drake import lcmt_panda_command

    msg = lcmt_panda_command()
    msg.utime, msg.control_mode_expected = utime, 1
    msg.num_joint_position, msg.joint_position = 7, list(PANDA_READY_Q)
    return msg.encode()


def test_a_command_is_judged_stale_when_it_can_first_have_arrived_not_when_a_late_stand_in_reads_it(
        tmp_path):
    """The stand-in shares the host's cores; the driver does not. A command fresh when the
    stand-in last looked is taken even if the stand-in reads it late (counted as its own
    lateness); one already stale then is expired; on time, the rule is the driver's."""
    from station.hardware.panda_lcm import wall_utime
    from station.standins.panda_lcm_peer import PandaLcmPeer, PandaPeerConfig

    peer = PandaLcmPeer(PandaPeerConfig("memq://", expire=0.05, realtime_priority=0,
                                        record=tmp_path / "r.npz"))
    now = wall_utime()
    peer._floor_utime = now - 90_000          # the stand-in last read 90 ms ago (it stalled)
    peer._on_command("PANDA_COMMAND", _command(now - 80_000))   # sent 10 ms after that read
    assert (peer.expired, peer.late_reads, len(peer.received)) == (0, 1, 1)
    peer._on_command("PANDA_COMMAND", _command(now - 200_000))  # 110 ms old at that read
    assert (peer.expired, len(peer.received)) == (1, 1)
    peer._floor_utime = wall_utime()          # on time: 60 ms old is stale, 20 ms is fresh
    peer._on_command("PANDA_COMMAND", _command(wall_utime() - 60_000))
    peer._on_command("PANDA_COMMAND", _command(wall_utime() - 20_000))
    assert (peer.expired, peer.late_reads, len(peer.received)) == (2, 1, 2)
    peer._on_command("PANDA_COMMAND", _command(wall_utime() + 60_000))  # from the future
    assert peer.expired == 3
    peer.save()
    record = dict(np.load(tmp_path / "r.npz"))
    assert (int(record["expired"]), int(record["late_reads"])) == (3, 1)
    assert "3 expired, 1 read late" in record_summary(record)


def test_arrival_gaps_bound_the_streams_pauses_from_below_without_the_stand_ins_stalls():
    # Three commands read on time 1 ms apart, then the stand-in stalls 80 ms and reads the 80
    # queued ones at once: no pause of the stream. Then a real 60 ms pause of the sender.
    received = [0.000, 0.001, 0.002] + [0.082] * 80 + [0.142]
    floor = [-0.0005, 0.0005, 0.0015] + [0.002] * 80 + [0.1415]
    gaps = arrival_gaps({"received": np.array(received), "read_floor": np.array(floor)})
    assert len(gaps) == len(received) - 1
    assert gaps[:82].max() < 1e-3
    assert gaps[-1] == pytest.approx(0.0595)
    assert len(arrival_gaps({"received": np.zeros(1), "read_floor": np.zeros(1)})) == 0


def test_an_lcm_socket_that_keeps_failing_is_a_typed_error_and_the_record_is_written(tmp_path):
    from station.standins.panda_lcm_peer import (
        MAX_READ_FAILURES,
        PandaLcmPeer,
        PandaPeerConfig,
        PandaPeerLcmError,
    )

    record = tmp_path / "commands.npz"
    peer = PandaLcmPeer(PandaPeerConfig("memq://", record=record, realtime_priority=0))
    peer._lcm = reads = _FailingReads(peer, fail_on="all")
    with pytest.raises(PandaPeerLcmError, match="reads in a row"):
        peer.run()
    assert reads.calls == MAX_READ_FAILURES
    assert record.exists()


def test_ctrl_c_stops_the_stand_in_as_sigterm_does(tmp_path):
    peer = _Peer(_url(41), tmp_path / "commands.npz")
    peer.process.send_signal(signal.SIGINT)
    _, err = peer.process.communicate(timeout=30)
    assert peer.process.returncode == 0, err
    assert (tmp_path / "commands.npz").exists()


def test_the_sender_skips_a_shared_write_while_the_host_holds_the_lock_and_never_waits():
    import multiprocessing
    import threading

    from station.hardware.panda_lcm import write_shared_unless_busy

    shared = multiprocessing.get_context("spawn").Array("d", 3)

    def write(values):
        values[:] = [1.0, 2.0, 3.0]

    held, release = threading.Event(), threading.Event()

    def host():  # the host copying the values, its thread then kept off the CPU
        with shared.get_lock():
            held.set()
            release.wait(10)

    thread = threading.Thread(target=host)
    thread.start()
    try:
        assert held.wait(10)
        assert write_shared_unless_busy(shared, write) is False  # at once, nothing written
        assert list(shared[:]) == [0.0, 0.0, 0.0]
    finally:
        release.set()
        thread.join()
    assert write_shared_unless_busy(shared, write) is True
    assert list(shared[:]) == [1.0, 2.0, 3.0]


class _Pipe:
    """The host's end of the sender's pipe: messages in, answers kept."""

    def __init__(self, *messages):
        self.inbox, self.answers = list(messages), []

    def poll(self, timeout=0):
        return bool(self.inbox)

    def recv(self):
        return self.inbox.pop(0)

    def send(self, message):
        self.answers.append(message)


def test_the_sender_replaces_the_samples_of_a_stop_only_while_they_are_not_yet_due():
    """A stop's replacement is spliced in by sample index (a motion that started late keeps
    its samples) only if that sample is still to be sent; otherwise it is refused and the
    motion goes on as planned. Either way the sender answers."""
    import multiprocessing

    from station.hardware.panda_lcm import _SHARED_SIZE, _Sender
    from station.hardware.panda_lcm_diagram import MakePandaLcmDiagram, with_play

    config = PandaLcmConfig("memq://")
    shared = multiprocessing.get_context("spawn").Array("d", _SHARED_SIZE)
    motion = np.array(PANDA_READY_Q) + np.linspace(0.0, 0.1, 100)[:, None]
    ramp = np.tile(motion[40], (5, 1))
    for tick, taken in ((1035, True), (1039, True), (1040, False)):  # sample 40 is due at 1040
        sender = _Sender(config, None, shared, "normal")
        sender.first_tick = 1000
        station = MakePandaLcmDiagram(config, sender.lcm, sender.tap)
        context = station.diagram.CreateDefaultContext()
        player, player_context = station.player, station.player.GetMyContextFromRoot(context)
        player.set_stream(player_context, with_play(player.stream(player_context), 1000, motion))
        sender.conn = _Pipe(("replace", 40, ramp))
        assert sender._messages(player, player_context, tick) is True
        assert sender.conn.answers == [("replaced", 40, taken)]
        samples = player.stream(player_context).samples
        expected = np.vstack([motion[:40], ramp]) if taken else motion
        np.testing.assert_array_equal(samples, expected)


def test_a_replacement_needs_a_motion_streaming_and_an_index_inside_it():
    from station.hardware.panda_lcm_diagram import StreamState, with_hold, with_replacement

    motion = np.array(PANDA_READY_Q) + np.linspace(0.0, 0.1, 10)[:, None]
    state = StreamState(100, motion, moving=True)
    ramp = motion[5:6]
    assert with_replacement(with_hold(state, motion[0]), 5, ramp, 0) is None  # holding
    assert with_replacement(state, 0, ramp, 0) is None  # that is a new motion, not a stop
    assert with_replacement(state, 10, ramp, 0) is None  # past its end: holding its end
    replaced = with_replacement(state, 5, ramp, 105)
    assert replaced.start == 100 and replaced.moving and len(replaced.samples) == 6


@pytest.mark.realtime
def test_a_stop_reaches_the_driver_as_a_deceleration_within_the_limits(tmp_path):
    """A stop half-way through a motion against the stand-in driver: the commands it
    receives are the host's record (the motion up to the cut, the deceleration, the hold),
    within Franka's limits, and the arm comes to rest short of the motion's end."""
    from motion import check_command_stream, stop_along_path
    from station.streaming import StreamStop

    url = _url(6)
    peer = _Peer(url, tmp_path / "commands.npz", "--expire", "0.05")
    try:
        with _streaming(url) as (arm, runner, stream):
            trajectory = _trajectory(runner.panda_q(), np.array([1.0, 0, 0, 0, 0, 0, 0]))
            t_stop = runner.time + 0.5 * trajectory.duration
            stop = StreamStop(lambda: runner.time >= t_stop,
                              lambda sent, rest, dt: stop_along_path(sent, rest, dt).samples)
            assert stream.play(trajectory, settle_time=0.3, stop=stop) is True
            runner.advance(0.2)
            _, recorded = stream.arrays()
    finally:
        record = peer.stop()
    assert record["expired"] == 0, record_summary(record)
    Q = record["q"]
    check = check_command_stream(np.arange(len(Q)) * 1e-3, Q)
    assert check.success, (check.status, record_summary(record))
    # The driver got the host's record: the motion's samples, then the deceleration, held.
    changes = np.flatnonzero(np.any(np.diff(recorded, axis=0) != 0, axis=1))
    moving = recorded[changes[0]:changes[-1] + 2]  # from the hold before to the rest after
    first = int(np.flatnonzero(np.all(np.isclose(Q, moving[1]), axis=1))[0]) - 1
    np.testing.assert_allclose(Q[first:first + len(moving)], moving, atol=1e-12)
    np.testing.assert_allclose(Q[-1], recorded[-1], atol=1e-12)
    assert np.abs(Q[-1] - trajectory.q_end).max() > 0.1  # stopped short of the end
