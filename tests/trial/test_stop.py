"""Clean stops: a signal ends the current step, the trial is logged as aborted (no verdict, out
of the success rates), the series stops, the app prints its summary and exits 128 + signal."""

from __future__ import annotations

import signal
import sys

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
