"""Clean stops: a signal ends the current step, the trial is logged as aborted (no verdict, out
of the success rates), the series stops, the app prints its summary and exits 128 + signal."""

from __future__ import annotations

import logging
import signal
import sys

import numpy as np
import pytest

from cell.paths import REPO_ROOT
from station.scenario import load_scenario
from trial.log import TrialLog
from trial.run import TrialConfig
from trial.series import SeriesConfig, run_series
from trial.stats import success_table
from trial.stop import ABORTED_STAGE, StopRequest, TrialAborted, exit_code, stop_on_signals


def test_stop_request_and_exit_codes():
    stop = StopRequest()
    stop.check("before perception")  # nothing requested: no-op
    assert exit_code(stop) == 0
    stop.request(signal.SIGTERM)
    with pytest.raises(TrialAborted, match="stopped by SIGTERM before planning"):
        stop.check("before planning")
    assert exit_code(stop) == 143
    interrupted = StopRequest()
    interrupted.request(signal.SIGINT)
    assert exit_code(interrupted) == 130


def test_signal_handler_sets_the_request_then_a_second_one_interrupts():
    # Restored to what it was: the default, or SIG_IGN when pytest runs in the background of
    # a shell without job control.
    before = signal.getsignal(signal.SIGINT)
    with stop_on_signals() as stop:
        signal.raise_signal(signal.SIGINT)
        assert stop.requested and stop.signal_name == "SIGINT"
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before  # restored


def test_a_stop_during_a_stage_aborts_the_trial_and_ends_the_series(tmp_path):
    """Ctrl-C while the grasp source runs: the stage finishes, the trial ends right after it
    as aborted (its result unused), nothing moved, and the series runs no further trial."""
    import trial.run as run_module

    stop = StopRequest()

    class _Source:
        hand = None

        def generate(self, obj, table_plane_O=None, view=None):
            stop.request(signal.SIGINT)  # as the handler would, while the stage runs
            return run_module.CandidateSet(False, "not used")

    config = SeriesConfig("no_camera", trials=3, trial=TrialConfig(oracle_perception=True))
    with TrialLog(tmp_path / "trials.sqlite") as log:
        outcomes = list(run_series(load_scenario("no_camera"), config, log, stop=stop,
                                   source=_Source()))
        rows = log.trials()
    assert len(outcomes) == 1 and len(rows) == 1
    row = rows[0]
    assert not row.success and row.failed_stage == ABORTED_STAGE
    assert row.extra["aborted"] == {"signal": "SIGINT", "where": "after grasp_source"}
    assert row.extra["arm_moved"] is False
    assert success_table(rows, by=("grasp_source",)) == []  # no verdict to count


class _StopDuring(StopRequest):
    """SIGTERM, as the handler would set it, at the ``k``-th read of the request once the
    stage ``stage`` has begun (its "before" check); ``reads`` counts them."""

    def __init__(self, stage: str, k: int) -> None:
        super().__init__()
        self.stage, self.k, self.reads = stage, k, None

    def check(self, where: str) -> None:
        if where == f"before {self.stage}":
            self.reads = 0
        super().check(where)

    @property
    def requested(self) -> bool:
        if self.signum is None and self.reads is not None:
            self.reads += 1
            if self.reads >= self.k:
                self.request(signal.SIGTERM)
        return self.signum is not None


class _Below:
    """``count`` candidates, the palm half a metre under the object (cheap to evaluate)."""

    name = "below"

    def __init__(self, count: int) -> None:
        from planner.hand import PlannerHand

        self.count, self.hand = count, PlannerHand()

    def generate(self, obj, table_plane_O=None, view=None):
        from trial.grasp_sources import CandidateSet

        X_OH = np.tile(np.eye(4), (self.count, 1, 1))
        X_OH[:, 2, 3] = -0.5
        return CandidateSet(True, "ok", X_OH, np.zeros((self.count, 7)))


@pytest.mark.parametrize("stage", ["grasp_source", "evaluation"])
def test_a_stop_during_the_grid_build_or_the_evaluation_aborts_the_trial_there(tmp_path, stage,
                                                                             caplog):
    """SIGTERM while the object's SDF grid is built (the grasp-source stage) or while 300
    candidates are evaluated: the computation reads the request between its chunks and ends
    at the read that saw it, unfinished, the trial is logged as aborted during that stage (not
    after it), nothing moved, and the series runs no further trial."""
    caplog.set_level(logging.INFO, logger="planner")
    stop = _StopDuring(stage, 3)
    config = SeriesConfig("no_camera", trials=2, trial=TrialConfig(oracle_perception=True))
    with TrialLog(tmp_path / "trials.sqlite") as log:
        outcomes = list(run_series(load_scenario("no_camera"), config, log, stop=stop,
                                   source=_Below(300)))
        rows = log.trials()
    assert len(outcomes) == 1 and len(rows) == 1
    row = rows[0]
    assert stop.reads == 3  # read more than once in the stage, and not once after the stop
    assert not row.success and row.failed_stage == ABORTED_STAGE
    assert row.extra["aborted"] == {"signal": "SIGTERM", "where": f"during {stage}"}
    assert row.extra["arm_moved"] is False
    assert row.num_candidates == (300 if stage == "evaluation" else 0)
    finished = {"grasp_source": "SDF grid ", "evaluation": "evaluated 300 grasps"}[stage]
    assert finished not in caplog.text  # what the computation logs when it is done


def test_sigterm_to_the_app_holds_logs_aborted_and_exits_143(tmp_path,
                                                             sigterm_during_annealing):
    log = tmp_path / "trials.sqlite"
    code, out, err = sigterm_during_annealing(
        [sys.executable, str(REPO_ROOT / "apps" / "run_grasp_trial.py"), "--log", str(log),
         "--scenario", "no_camera", "--oracle-perception", "--trials", "3",
         "--sa-iterations", "20000", "--verbose"])
    assert code == 143, err
    assert "stopped by SIGTERM" in out and "success 0/0" in out
    # The annealing itself ends at its next block, not after the whole schedule.
    assert "annealing stopped at step" in err and "sa: 20000/20000" not in err, err
    with TrialLog(log) as trials:
        (row,) = trials.trials()
    assert row.failed_stage == ABORTED_STAGE and row.extra["aborted"]["signal"] == "SIGTERM"
    assert row.extra["arm_moved"] is False


class _StopAt(StopRequest):
    """SIGTERM, as the handler would set it, once the station's time reaches ``t`` [s]."""

    def __init__(self, runner, t: float) -> None:
        super().__init__()
        self.runner, self.t = runner, t

    @property
    def requested(self) -> bool:
        if self.signum is None and self.runner.time >= self.t:
            self.request(signal.SIGTERM)
        return self.signum is not None


def _timed(q0, dq):
    from motion import time_joint_path

    timed = time_joint_path(np.array([q0, q0 + np.asarray(dq, float)]))
    assert timed.success, timed.status
    return timed.trajectory


def test_a_stop_while_an_arm_phase_streams_decelerates_on_its_path_and_aborts_in_the_twin():
    """SIGTERM half-way through the pre-grasp motion: the trial's execution ends there, not
    after the phase: the arm decelerates along the phase's path within Franka's limits (the
    1 kHz record, as the trial log stores it), comes to rest short of the phase's end and
    holds; TrialAborted says where."""
    from on_path import distance_to_polyline  # tests/on_path.py

    from motion import check_command_stream
    from motion.plan import PlannedPhase, PlanResult
    from motion.stopping import StopRampConfig
    from station.streaming import CommandStream
    from station.twin.runner import StationSimulation
    from trial.execute import execute_plan

    with StationSimulation(load_scenario("no_camera")) as sim:
        sim.advance(0.05)
        stream = CommandStream(sim)
        q0 = stream.position
        pregrasp = _timed(q0, [0.8, 0, 0, 0, 0, 0.3, 0])
        later = [PlannedPhase(name, None, _timed(pregrasp.q_end, [0, 0, 0, 0, 0, 0, 0.1]))
                 for name in ("approach", "lift", "return")]
        plan = PlanResult(True, "ok", motions=[PlannedPhase("pregrasp", None, pregrasp),
                                               *later])
        stop = _StopAt(sim, 0.0)
        stop.t = sim.time + 0.2 + 0.5 * pregrasp.duration  # after the pre-shape (~0.2 s)
        with pytest.raises(TrialAborted, match="SIGTERM during execution phase pregrasp"):
            execute_plan(sim, stream, plan, np.zeros(7), stop=stop)
        stopped_at = sim.time
        sim.advance(0.5)  # the arm holds
        t, Q = stream.arrays()
        check = check_command_stream(t, Q)
        assert check.success, check.status
        _, samples = pregrasp.sample(1e-3)
        assert distance_to_polyline(Q, samples).max() < 1e-6
        moving = np.flatnonzero(np.any(np.diff(Q, axis=0) != 0.0, axis=1))
        at_rest = t[moving[-1] + 1]
        assert at_rest - stop.t <= 0.05 + max(StopRampConfig().blends)  # read every 50 ms
        assert stopped_at <= at_rest + 1e-3  # the trial ended as soon as the arm was at rest
        assert np.abs(Q[-1] - pregrasp.q_end).max() > 0.1  # short of the phase's end
        assert np.all(Q[moving[-1] + 1:] == Q[-1])
        assert np.abs(sim.panda_q() - Q[-1]).max() < 1e-3  # the twin's arm holds it


def test_a_stop_while_the_hand_closes_holds_its_fingers_and_aborts_in_the_twin():
    """SIGTERM 0.3 s into the close (empty hand, the fingers would close for over a second):
    the trial ends within the hand's 10 ms read, its fingers hold short of closed, and
    TrialAborted says where."""
    from motion.plan import PlannedPhase, PlanResult
    from station.hand_primitives import HandPrimitiveConfig
    from station.streaming import CommandStream
    from station.twin.runner import StationSimulation
    from trial.execute import execute_plan

    with StationSimulation(load_scenario("no_camera")) as sim:
        sim.advance(0.05)
        stream = CommandStream(sim)
        q0 = stream.position
        phases, q = [], q0
        for name in ("pregrasp", "approach", "lift", "return"):
            phases.append(PlannedPhase(name, None, _timed(q, [0, 0, 0, 0, 0, 0, 0.05])))
            q = phases[-1].trajectory.q_end
        stop = _StopAt(sim, float("inf"))
        commands = []
        original = sim.command_hand

        def command_hand(command):  # the second hand command is the close (after pre-shape)
            original(command)
            commands.append(sim.time)
            if len(commands) == 2:
                stop.t = sim.time + 0.3

        sim.command_hand = command_hand
        with pytest.raises(TrialAborted, match="SIGTERM during execution phase close"):
            execute_plan(sim, stream, PlanResult(True, "ok", motions=phases), np.zeros(7),
                         stop=stop)
        ended = sim.time
        assert ended - stop.t <= 2 * HandPrimitiveConfig().check_period + 1e-9
        held = np.asarray(sim.hand_state().grasp_q)
        sim.advance(0.5)
        after = np.asarray(sim.hand_state().grasp_q)
        assert 0.05 < held[1] < 2.0  # on the way, short of closed
        assert np.abs(after[1:4] - held[1:4]).max() < 0.02  # and the fingers hold there


def test_move_arm_stopped_by_a_signal_holds_where_it_came_to_rest():
    from station.twin.runner import StationSimulation
    from trial.move import move_arm

    scenario = load_scenario("no_camera")
    with StationSimulation(scenario) as sim:
        q0 = sim.panda_q()
        goal = q0 + np.array([0.8, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        stop = _StopAt(sim, sim.time + 0.4)
        result = move_arm(sim, scenario, goal, stop=stop)
        assert not result.success and result.status == "stopped", result.status
        assert stop.signal_name == "SIGTERM"
        sim.advance(0.3)
        held = sim.panda_q()
        assert 0.05 < held[0] - q0[0] < 0.7  # on the way, short of the goal
        sim.advance(0.5)
        assert np.abs(sim.panda_q() - held).max() < 1e-4  # and holds there


def test_sigterm_while_an_arm_phase_streams_stops_it_on_its_path_and_exits_143(
        tmp_path, sigterm_after_line):
    """The app on the twin, SIGTERM while the pre-grasp motion streams: the stream reads it
    (the trial is logged as aborted during an arm phase, not before the next one) and stops
    it, along the path or, when the signal lands in the motion's last 0.2 s, at its end (the
    log says which); the 1 kHz record is within Franka's limits, and the app exits 143."""
    from motion import check_command_stream

    log = tmp_path / "trials.sqlite"
    code, out, err, _ = sigterm_after_line(
        [sys.executable, str(REPO_ROOT / "apps" / "run_grasp_trial.py"), "--log", str(log),
         "--oracle-perception", "--sa-iterations", "8000", "--verbose"],
        lambda line: "execution phase pregrasp: streaming" in line, delay=0.1)
    assert code == 143, err
    assert "stopped by SIGTERM" in out and "success 0/0" in out
    assert "stop: decelerating along the path" in err or "the motion ends within" in err, err
    with TrialLog(log) as trials:
        (row,) = trials.trials()
        t, Q = trials.trajectory(row.id)
    assert row.failed_stage == ABORTED_STAGE and row.extra["arm_moved"] is True
    assert row.extra["aborted"]["where"].startswith("during execution phase "), row.extra
    check = check_command_stream(t, Q)
    assert check.success, check.status
