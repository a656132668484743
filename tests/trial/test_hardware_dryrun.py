"""A whole trial on the hardware station against its stand-ins, each a process of its own:
``apps/panda_lcm_sim.py`` (drake-franka-driver over LCM on loopback), ``apps/barrett_can_sim.py``
(the BH8-282's pucks on python-can's udp_multicast), and a RealSense recording of the twin's view
(``apps/record_twin_view.py``)."""

from __future__ import annotations

import importlib.util
import re
import signal
import subprocess
import sys

import numpy as np
import pytest
from free_ports import lcm_url, multicast_group  # tests/free_ports.py (tests/ is on sys.path)

from cell.panda import PANDA_DRIVER_EXPIRE, PANDA_READY_Q
from cell.paths import REPO_ROOT
from station.standins.panda_lcm_peer import arrival_gaps, record_summary

pytestmark = pytest.mark.realtime


def _app(name):
    spec = importlib.util.spec_from_file_location(name, REPO_ROOT / "apps" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class _Process:
    def __init__(self, app: str, *args: str):
        self.process = subprocess.Popen([sys.executable, str(REPO_ROOT / "apps" / app), *args],
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True, cwd=REPO_ROOT)
        line = self.process.stdout.readline()
        assert line, self.process.stderr.read()

    def stop(self) -> None:
        self.process.send_signal(signal.SIGTERM)
        _, err = self.process.communicate(timeout=30)
        assert self.process.returncode == 0, err


@pytest.fixture
def buses(tmp_path):
    """A unique LCM URL and CAN group, and a scenario fragment naming the CAN group."""
    url, group = lcm_url(), multicast_group(75)
    fragment = tmp_path / "can.yaml"
    fragment.write_text("model_drivers:\n  bh282: !BarrettHandDriver\n"
                        f"    can_interface: udp_multicast\n    can_channel: {group}\n")
    return url, group, fragment


def test_a_dry_run_trial_through_lcm_and_can_reaches_a_verdict(tmp_path, buses):
    from motion import check_command_stream
    from trial.log import TrialLog

    url, group, fragment = buses
    recording = tmp_path / "view.db3"
    assert _app("record_twin_view").main(["--out", str(recording), "--frames", "2"]) == 0
    # The recording named by the scenario (the realsense map), not on the command line.
    fragment.write_text(fragment.read_text()
                        + f"realsense:\n  camera0: {{recording: {recording}}}\n")
    panda = _Process("panda_lcm_sim.py", "--lcm-url", url, "--record",
                     str(tmp_path / "commands.npz"))
    pucks = _Process("barrett_can_sim.py", "--channel", group, "--object-at", "1.3")
    log, artifacts = tmp_path / "trials.sqlite", tmp_path / "artifacts"
    args = ["--hardware", "--scenario", "hardware_dryrun", str(fragment), "--lcm-url", url,
            "--sa-iterations", "2000", "--log", str(log), "--artifacts", str(artifacts)]
    try:
        code = _app("run_grasp_trial").main(args)
    finally:
        panda.stop()
        pucks.stop()
    # The series loop of the twin runs the cell too: its resume finds the trial done (on
    # stand-ins of its own, so the first run's command record ends with that run).
    panda = _Process("panda_lcm_sim.py", "--lcm-url", url, "--record",
                     str(tmp_path / "commands_resume.npz"))
    pucks = _Process("barrett_can_sim.py", "--channel", group, "--object-at", "1.3")
    try:
        again = _app("run_grasp_trial").main([*args, "--resume"])
    finally:
        panda.stop()
        pucks.stop()
    assert code == 0 and again == 0
    with TrialLog(log) as trials:
        (row,) = trials.trials()
    assert row.hardware and not row.oracle_perception and row.object_set == "hardware"
    assert row.series_k == 0 and row.series_key
    assert (artifacts / f"trial_{row.id:05d}" / "rgb.png").is_file()
    # The whole protocol ran and held: perception on the recording, the seeded SA and planning
    # are deterministic, the stand-in arm follows its commands, and the stand-in pucks stall
    # on an object at 1.3 rad, which the hand's judge counts as held.
    assert row.success and row.failed_stage is None, (row.failed_stage, row.reason)
    assert row.extra["judge"]["status"] == "held"
    assert row.extra["judge_kind"] == "hand"
    record = np.load(tmp_path / "commands.npz")
    Q = record["q"]
    assert record["expired"] == 0 and len(Q) > 5000, record_summary(record)
    np.testing.assert_allclose(Q[0], PANDA_READY_Q, atol=1e-9)
    check = check_command_stream(np.arange(len(Q)) * 1e-3, Q)
    assert check.success, check.status
    # What the driver requires of the stream: every command fresh when it arrives (none expired,
    # above) and no pause as long as its --expire_sec (as the commands arrived, bounded below:
    # the stand-in's own stalls are not the stream's). The sender's 20 ms target is a figure of
    # the machine it runs on (the hypervisor here stalls real-time processes 10-20 ms at
    # times): benchmarks/bench_panda_stream.py measures it.
    assert arrival_gaps(record).max() < PANDA_DRIVER_EXPIRE, record_summary(record)
    stream = row.extra["command_stream"]  # the trial logs the stream as the sender measured it
    assert stream["sent"] > 5000 and stream["max_gap"] < PANDA_DRIVER_EXPIRE
    assert re.fullmatch(r"SCHED_FIFO \d+|nice -\d+|normal", stream["scheduling"])
    assert np.abs(Q - Q[0]).max() > 0.3  # the arm went somewhere and came back
    np.testing.assert_allclose(Q[-1], Q[0], atol=1e-6)


def test_a_hand_that_does_not_answer_stops_the_trial_before_the_arm_moves(tmp_path, buses,
                                                                           capsys):
    url, group, fragment = buses
    panda = _Process("panda_lcm_sim.py", "--lcm-url", url, "--record",
                     str(tmp_path / "commands.npz"))
    pucks = _Process("barrett_can_sim.py", "--channel", group, "--mute")
    recording = tmp_path / "none.db3"
    recording.write_bytes(b"")  # never opened: the hand fails first
    try:
        code = _app("run_grasp_trial").main([
            "--hardware", "--scenario", "hardware_dryrun", str(fragment), "--lcm-url", url,
            "--recording", str(recording), "--log", str(tmp_path / "trials.sqlite")])
    finally:
        panda.stop()
        pucks.stop()
    assert code == 2
    assert "did not answer" in capsys.readouterr().err
    assert not (tmp_path / "trials.sqlite").exists()
    Q = np.load(tmp_path / "commands.npz")["q"]
    assert len(Q) > 0  # the arm was held (commanded) while the hand was woken
    np.testing.assert_array_equal(Q, np.repeat(Q[:1], len(Q), axis=0))  # and never moved


def test_a_silent_arm_ends_the_trial_and_the_series_with_exit_1(tmp_path, buses, capsys):
    """The driver stops publishing status while the host computes: the sender's watchdog
    holds the arm, the trial is logged as failed with that reason, the app exits 1."""
    from trial.log import TrialLog

    url, group, fragment = buses
    recording = tmp_path / "view.db3"
    assert _app("record_twin_view").main(["--out", str(recording), "--frames", "2"]) == 0
    panda = _Process("panda_lcm_sim.py", "--lcm-url", url, "--record",
                     str(tmp_path / "commands.npz"), "--drop-status-after", "4")
    pucks = _Process("barrett_can_sim.py", "--channel", group, "--object-at", "1.3")
    log = tmp_path / "trials.sqlite"
    try:
        code = _app("run_grasp_trial").main([
            "--hardware", "--scenario", "hardware_dryrun", str(fragment), "--lcm-url", url,
            "--recording", str(recording), "--sa-iterations", "2000", "--trials", "2",
            "--log", str(log)])
    finally:
        panda.stop()
        pucks.stop()
    assert code == 1
    assert "stopped by the cell" in capsys.readouterr().err
    with TrialLog(log) as trials:
        (row,) = trials.trials()  # the series ended after the first trial
    assert not row.success and row.extra["error_type"] == "PandaFaultError"
    assert row.extra["cell_fault"] is True  # a station.errors.CellFaultError
    assert "silent" in row.reason
    Q = np.load(tmp_path / "commands.npz")["q"]
    np.testing.assert_array_equal(Q, np.repeat(Q[:1], len(Q), axis=0))  # only ever held


def test_sigterm_during_a_hardware_trial_holds_logs_it_aborted_and_exits_143(
        tmp_path, buses, sigterm_during_annealing):
    from trial.log import TrialLog

    url, group, fragment = buses
    recording = tmp_path / "view.db3"
    assert _app("record_twin_view").main(["--out", str(recording), "--frames", "2"]) == 0
    panda = _Process("panda_lcm_sim.py", "--lcm-url", url, "--record",
                     str(tmp_path / "commands.npz"))
    pucks = _Process("barrett_can_sim.py", "--channel", group, "--object-at", "1.3")
    log = tmp_path / "trials.sqlite"
    try:
        code, out, err = sigterm_during_annealing(
            [sys.executable, str(REPO_ROOT / "apps" / "run_grasp_trial.py"), "--hardware",
             "--scenario", "hardware_dryrun", str(fragment), "--lcm-url", url, "--recording",
             str(recording), "--sa-iterations", "20000", "--trials", "2", "--log", str(log),
             "--verbose"])
    finally:
        panda.stop()
        pucks.stop()
    assert code == 143, err
    assert "stopped by SIGTERM" in out
    with TrialLog(log) as trials:
        (row,) = trials.trials()
    assert row.hardware and row.failed_stage == "aborted"
    assert row.extra["aborted"]["signal"] == "SIGTERM"
    Q = np.load(tmp_path / "commands.npz")["q"]
    np.testing.assert_array_equal(Q, np.repeat(Q[:1], len(Q), axis=0))  # held, never moved


def test_eye_to_hand_on_the_cell_moves_planned_and_checked_and_fails_cleanly(tmp_path, buses):
    """calibrate_camera --hardware (eye-to-hand) against the stand-ins: every calibration pose
    is reached by a planned, checked motion streamed over LCM; the recording's board lies on
    the table (it does not move with the hand), so the solve fails as a calibration failure
    (exit 1, a message), not a traceback."""
    from motion import check_command_stream

    url, group, fragment = buses
    recording = tmp_path / "view.db3"
    assert _app("record_twin_view").main(["--out", str(recording), "--frames", "2"]) == 0
    panda = _Process("panda_lcm_sim.py", "--lcm-url", url, "--record",
                     str(tmp_path / "commands.npz"))
    pucks = _Process("barrett_can_sim.py", "--channel", group)
    try:
        code = _app("calibrate_camera").main([
            "--hardware", "--scenario", "hardware_dryrun", str(fragment), "--lcm-url", url,
            "--recording", str(recording), "--poses", "4", "--out", str(tmp_path / "cal")])
    finally:
        panda.stop()
        pucks.stop()
    assert code == 1
    record = np.load(tmp_path / "commands.npz")
    Q = record["q"]
    assert np.abs(Q - Q[0]).max() > 0.3  # it went to the calibration poses
    check = check_command_stream(np.arange(len(Q)) * 1e-3, Q)
    assert check.success, check.status
    assert arrival_gaps(record).max() < PANDA_DRIVER_EXPIRE, record_summary(record)  # as above


def test_the_demo_runs_on_the_cell_planned_checked_and_judged_by_the_hand(tmp_path, buses,
                                                                          capsys):
    """apps/station_demo.py --hardware against the stand-ins: the arm goes from its measured
    position over the scenario's object (planned, then a straight descent), the hand closes
    until the pucks stall, lift and rotations follow; every command within Franka's limits."""
    from motion import check_command_stream

    url, group, fragment = buses
    panda = _Process("panda_lcm_sim.py", "--lcm-url", url, "--record",
                     str(tmp_path / "commands.npz"))
    pucks = _Process("barrett_can_sim.py", "--channel", group, "--object-at", "1.3")
    try:
        code = _app("station_demo").main(["--hardware", "--scenario", "hardware_dryrun",
                                          str(fragment), "--lcm-url", url])
    finally:
        panda.stop()
        pucks.stop()
    out = capsys.readouterr().out
    assert code == 0, out
    assert "held" in out and "judge (hand): held" in out
    record = np.load(tmp_path / "commands.npz")
    Q = record["q"]
    assert record["expired"] == 0, record_summary(record)
    np.testing.assert_allclose(Q[0], PANDA_READY_Q, atol=1e-9)
    assert check_command_stream(np.arange(len(Q)) * 1e-3, Q).success
    assert np.abs(Q[:, 6] - Q[0, 6]).max() > 1.2  # joint 7 rotated by about 90 degrees


def test_move_arm_with_the_serial_bh8_262_wakes_it_and_moves(tmp_path, buses, capsys):
    """The older hand behind the same runner: apps/barrett_serial_sim.py's device as the
    scenario's serial_port, apps/move_arm.py --with-hand wakes it (HI) and plans with its
    measured posture."""
    url, _, _ = buses
    hand = _Process("barrett_serial_sim.py")
    device = hand.process.stdout.readline().strip()
    fragment = tmp_path / "serial.yaml"
    fragment.write_text("model_drivers:\n  bh282: !BarrettHandDriver\n"
                        f"    serial_port: {device}\n")
    panda = _Process("panda_lcm_sim.py", "--lcm-url", url)
    try:
        code = _app("move_arm").main(["--hardware", "--scenario", "hardware_dryrun",
                                      str(fragment), "--lcm-url", url, "--with-hand", "--to",
                                      "0.1", "-0.7", "0", "-2.3", "0", "1.6", "0.8"])
    finally:
        panda.stop()
        hand.stop()
    out = capsys.readouterr().out
    assert code == 0, out
    assert out.startswith("arrived")
