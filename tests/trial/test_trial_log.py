"""trial.log / stats and apps/trial_report.py: exact round trips, crash safety, rates."""

from __future__ import annotations

import csv
import importlib.util
import math
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import types
import zlib

import numpy as np
import pytest

from cell.paths import REPO_ROOT
from trial.log import SCHEMA_VERSION, TrialLog, TrialLogError, TrialRecord
from trial.log_io import decode_array, encode_array, scenario_hash
from trial.stats import (
    ALL,
    TrialStatsError,
    failure_counts,
    success_table,
    wilson_interval,
)

APP = REPO_ROOT / "apps" / "trial_report.py"
Z95 = 1.959964


def _trajectory(seed: int, n: int = 2000, noise: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3 + 0.25
    s = np.linspace(0.0, 1.0, n)[:, None]
    q0, q1 = rng.uniform(-1.5, 1.5, (2, 7))
    q = q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5) + rng.normal(0, noise, (n, 7))
    return t, q


def _record(seed: int = 0, source: str = "sa", obj: str = "cylinder_r4_h15",
            success: bool = True, trajectory: bool = True, **changes) -> TrialRecord:
    t, q = _trajectory(seed) if trajectory else (None, None)
    fields = dict(
        object_name=obj, object_set="primitives", split=None, grasp_source=source, seed=seed,
        scenario_name="sim_default", scenario_hash=scenario_hash("scenario: 1\n"),
        code_revision="f4a898b-dirty", success=success,
        failed_stage=None if success else "planning", reason=None if success else "no IK",
        stage_times={"perception": 0.125, "planning": 1.0 / 3.0},
        chosen_grasp={"X_OH": np.eye(4), "q": [0.1] * 7, "scores": {"epsilon": 0.07}},
        chosen_index=3, epsilon=np.float64(0.0712), interpenetration=1.5e-7,
        num_candidates=np.int64(20), oracle_perception=True, hardware=False,
        force_closure=True, mu=0.5,
        trajectory_t=t, trajectory_q=q, extra={"phases": ["approach", "lift"]})
    fields.update(changes)
    return TrialRecord(**fields)


def test_round_trip_of_all_fields_and_exact_trajectory(tmp_path):
    record = _record(seed=4)
    with TrialLog(tmp_path / "sub" / "trials.sqlite") as log:
        trial_id = log.append(record)
        row = log.trial(trial_id)
        t, q = log.trajectory(trial_id)
    assert row.id == trial_id == 1
    for name in ("object_name", "object_set", "split", "grasp_source", "seed", "scenario_name",
                 "scenario_hash", "code_revision", "success", "failed_stage", "reason",
                 "stage_times", "chosen_index", "epsilon", "interpenetration",
                 "num_candidates", "oracle_perception", "hardware", "force_closure", "mu",
                 "extra"):
        assert getattr(row, name) == getattr(record, name), name
    assert row.chosen_grasp["X_OH"] == np.eye(4).tolist()
    assert row.started_at and row.logged_at >= row.started_at
    assert row.trajectory_samples == 2000
    assert row.trajectory_duration == pytest.approx(1.999)
    assert t.dtype == q.dtype == np.float64 and q.shape == (2000, 7)
    assert t.tobytes() == record.trajectory_t.tobytes()
    assert q.tobytes() == record.trajectory_q.tobytes()


def test_codec_is_bit_exact_for_special_values_and_empty_arrays():
    special = np.array([[np.nan, np.inf, -np.inf, -0.0, 5e-324, 1.7e308, -1.7e308]] * 5)
    for values in (special, np.zeros((0, 7)), np.zeros(0), _trajectory(1)[1]):
        order, blob = encode_array(values)
        assert decode_array(blob, order, values.shape).tobytes() == values.tobytes()
    smooth = _trajectory(1, noise=0.0)[1]
    order, blob = encode_array(smooth)
    assert order > 0 and len(blob) < 0.6 * len(zlib.compress(smooth.tobytes()))  # pays off
    with pytest.raises(TrialLogError, match="(?i)corrupt"):
        decode_array(blob[:-1] + b"x", order, (2000, 7))


def test_no_trajectory_and_filters(tmp_path):
    with TrialLog(tmp_path / "trials.sqlite") as log:
        log.append(_record(0, "sa", "box", trajectory=False, started_at="2024-01-01T00:00:00"))
        log.append(_record(1, "sa", "mug", success=False, split="test"))
        log.append(_record(2, "multifingan", "box", success=False))
        row = log.trial(1)
        assert row.trajectory_samples == 0 and row.trajectory_duration is None
        assert row.started_at == "2024-01-01T00:00:00"
        with pytest.raises(TrialLogError, match="no recorded trajectory"):
            log.trajectory(1)
        with pytest.raises(TrialLogError, match="No trial with id 9"):
            log.trajectory(9)
        assert [r.id for r in log.trials(grasp_source="sa")] == [1, 2]
        assert [r.id for r in log.trials(success=False, object_name=["box", "x"])] == [3]
        assert [r.id for r in log.trials(split=None)] == [1, 3]
        assert [r.id for r in log.trials(split="test", seed=1)] == [2]
        with pytest.raises(TrialLogError, match="Cannot filter trials by 'stage_times'"):
            log.trials(stage_times={})


def test_invalid_records_are_rejected_and_nothing_is_written(tmp_path):
    with TrialLog(tmp_path / "trials.sqlite") as log:
        with pytest.raises(TrialLogError, match="both trajectory_t and trajectory_q"):
            log.append(_record(trajectory_q=None))
        with pytest.raises(TrialLogError, match=r"\(n,\) and trajectory_q"):
            log.append(_record(trajectory_t=np.zeros(3)))
        with pytest.raises(TrialLogError, match="marked successful"):
            log.append(_record(failed_stage="judge"))
        with pytest.raises(TrialLogError, match="'extra' is not JSON"):
            log.append(_record(extra={"f": object()}))
        assert log.trials() == []
        log.append(_record(epsilon=math.nan))
        assert log.trial(1).epsilon is None


def test_wal_mode_schema_version_and_foreign_files(tmp_path):
    path = tmp_path / "trials.sqlite"
    TrialLog(path).close()
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    conn.close()
    with pytest.raises(TrialLogError, match=f"schema version {SCHEMA_VERSION + 1}"):
        TrialLog(path)
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as conn:
        conn.execute("CREATE TABLE t (x)")
    with pytest.raises(TrialLogError, match="not a trial log"):
        TrialLog(other)
    (tmp_path / "text.sqlite").write_text("not a database at all" * 10)
    with pytest.raises(TrialLogError, match="Cannot open trial log"):
        TrialLog(tmp_path / "text.sqlite")


def test_reader_sees_only_finished_trials(tmp_path, monkeypatch):
    path = tmp_path / "trials.sqlite"
    writer, reader = TrialLog(path), TrialLog(path)
    writer.append(_record(0))
    seen_during_write = []
    real_execute = sqlite3.Connection.execute

    class SpyConnection:  # runs a reader query right before the trajectory insert
        def __init__(self, conn):
            self._conn = conn

        def __getattr__(self, name):
            return getattr(self._conn, name)

        def execute(self, sql, *params):
            if sql.startswith("INSERT INTO trajectories"):
                seen_during_write.append([r.id for r in reader.trials()])
            return real_execute(self._conn, sql, *params)

    monkeypatch.setattr(writer, "_conn", SpyConnection(writer._conn))
    writer.append(_record(1))
    assert seen_during_write == [[1]]  # trial 2 is invisible until its trajectory is in
    assert [r.id for r in reader.trials()] == [1, 2]
    writer.close()
    reader.close()


_WRITER = """
import sys
import numpy as np
from trial.log import TrialLog, TrialRecord
log = TrialLog(sys.argv[1])
for seed in range(100000):
    n = 4000 if seed % 2 else 50  # long (slow to encode) and short (quick commits) trials
    rng = np.random.default_rng(seed)
    q = np.cumsum(rng.normal(0.0, 1e-4, (n, 7)), axis=0)
    record = TrialRecord('box', 'primitives', None, 'sa', seed, 's', 'h', 'r', True, None,
                         None, {}, None, None, None, None, 0, False, False,
                         np.arange(n) * 1e-3, q)
    print(log.append(record), seed, flush=True)
"""


def test_sigkill_during_writes_leaves_every_finished_trial(tmp_path):
    path = tmp_path / "trials.sqlite"
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(path)], cwd=REPO_ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    watchdog = threading.Timer(300.0, proc.kill)  # a guard against a hang, not a time limit
    watchdog.start()
    printed = {}
    try:
        while len(printed) < 20:
            line = proc.stdout.readline()
            assert line, f"writer ended early: {proc.stderr.read()}"
            trial_id, seed = map(int, line.split())
            printed[trial_id] = seed
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        watchdog.cancel()
        proc.kill()
        proc.wait()
    for line in proc.stdout.read().splitlines():  # lines printed before the kill landed
        if len(line.split()) == 2:
            trial_id, seed = map(int, line.split())
            printed[trial_id] = seed
    assert proc.returncode == -signal.SIGKILL
    with TrialLog(path) as log:
        rows = {r.id: r for r in log.trials()}
        assert set(printed) <= set(rows) and len(rows) <= len(printed) + 1
        for trial_id, row in rows.items():  # the one committed but not printed is whole too
            t, q = log.trajectory(trial_id)
            n = 4000 if row.seed % 2 else 50
            noise = np.random.default_rng(row.seed).normal(0.0, 1e-4, (n, 7))
            assert q.tobytes() == np.cumsum(noise, axis=0).tobytes() and t.shape == (n,)
    with sqlite3.connect(path) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchall() == [("ok",)]


def _wilson_reference(k: int, n: int) -> tuple[float, float]:
    p, z2 = k / n, Z95**2
    center = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return center - half, center + half


@pytest.mark.parametrize("k", [0, 5, 10])
def test_wilson_interval_against_the_formula(k):
    assert wilson_interval(k, 10) == pytest.approx(_wilson_reference(k, 10), abs=1e-6)


def test_wilson_interval_textbook_values_and_edges():
    # Newcombe (1998), Stat. Med. 17:857, table I, method 3 (Wilson score, no correction).
    for k, n, low, high in ((81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605),
                            (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718)):
        assert wilson_interval(k, n) == pytest.approx((low, high), abs=5e-5)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    assert wilson_interval(0, 10) == (0.0, pytest.approx(0.277533, abs=1e-6))  # exact 0
    assert wilson_interval(10, 10) == (pytest.approx(0.722467, abs=1e-6), 1.0)  # exact 1
    narrow, wide = wilson_interval(5, 10, 0.5), wilson_interval(5, 10, 0.99)
    assert wide[0] < narrow[0] < 0.5 < narrow[1] < wide[1]
    for bad in ((11, 10, 0.95), (-1, 10, 0.95), (1, 10, 1.0), (1, 10, 0.0)):
        with pytest.raises(TrialStatsError):
            wilson_interval(*bad)


def _rows():
    outcomes = [("sa", "box", True), ("sa", "box", False), ("sa", "mug", True),
                ("multifingan", "box", True)]
    return [{"grasp_source": s, "object_name": o, "success": ok,
             "failed_stage": None if ok else "execution"} for s, o, ok in outcomes]


def test_success_table_groups_with_totals_per_source():
    table = success_table(_rows())
    got = [(r.group["grasp_source"], r.group["object_name"], r.n, r.successes) for r in table]
    assert got == [("multifingan", ALL, 1, 1), ("multifingan", "box", 1, 1),
                   ("sa", ALL, 3, 2), ("sa", "box", 2, 1), ("sa", "mug", 1, 1)]
    assert table[2].is_total and not table[3].is_total
    assert table[3].rate == 0.5 and (table[3].low, table[3].high) == wilson_interval(1, 2)
    assert [r.n for r in success_table(_rows(), by=("object_name",))] == [3, 1]
    assert failure_counts(_rows()) == {"sa": {"execution": 1}}
    with pytest.raises(TrialStatsError, match="no field 'colour'"):
        success_table(_rows(), by=("colour",))


def _load_app():
    spec = importlib.util.spec_from_file_location("trial_report", APP)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_report_app_writes_csv_and_checks_limits(tmp_path, monkeypatch, capsys):
    path = tmp_path / "trials.sqlite"
    with TrialLog(path) as log:
        for i, (source, obj, ok) in enumerate([("sa", "box", True), ("sa", "box", False),
                                                ("sa", "mug", True), ("mfg", "box", False)]):
            log.append(_record(i, source, obj, success=ok))
        log.append(_record(4, "sa", "box", success=False, oracle_perception=False))
    app = _load_app()
    assert app.main(["--log", str(path)]) == 0
    with (tmp_path / "trials_report.csv").open() as f:
        table = list(csv.DictReader(f))
    # Camera and oracle-perception trials of one source are separate groups, never pooled.
    assert [(r["mode"], r["object_name"], r["n"], r["successes"]) for r in table] == [
        ("mfg/oracle/sim", ALL, "1", "0"), ("mfg/oracle/sim", "box", "1", "0"),
        ("sa/camera/sim", ALL, "1", "0"), ("sa/camera/sim", "box", "1", "0"),
        ("sa/oracle/sim", ALL, "3", "2"), ("sa/oracle/sim", "box", "2", "1"),
        ("sa/oracle/sim", "mug", "1", "1")]
    assert float(table[5]["wilson_low"]) == pytest.approx(wilson_interval(1, 2)[0], abs=1e-12)
    out = capsys.readouterr().out
    assert "mode sa/oracle/sim: planning 1" in out and "mode sa/camera/sim: planning 1" in out
    assert app.main(["--log", str(path), "--by", "source", "--csv", str(tmp_path / "s.csv")]) == 0
    assert (tmp_path / "s.csv").read_text().splitlines()[0].startswith("mode,n,")
    assert app.main(["--log", str(path), "--by", "object", "--csv", str(tmp_path / "o.csv")]) == 0
    with (tmp_path / "o.csv").open() as f:
        by_object = {(r["setup"], r["object_name"]): r["n"] for r in csv.DictReader(f)}
    assert by_object[("camera/sim", "box")] == "1" and by_object[("oracle/sim", "box")] == "3"

    calls = []
    fake = types.ModuleType("motion.limits")
    fake.check_command_stream = lambda t, q: calls.append((t, q)) or types.SimpleNamespace(
        success=False, status="joint 4 jerk limit exceeded")
    monkeypatch.setitem(sys.modules, "motion.limits", fake)
    assert app.main(["--log", str(path), "--trial", "2", "--check-limits"]) == 1
    assert calls[0][1].tobytes() == _trajectory(1)[1].tobytes()
    assert "jerk limit exceeded" in capsys.readouterr().out
    assert app.main(["--log", str(path), "--trial", "7"]) == 2
    assert "holds 5 trials, ids 1-5" in capsys.readouterr().err


def test_report_app_plots_lists_ids_and_keeps_filtered_reports_apart(tmp_path, capsys):
    path = tmp_path / "trials.sqlite"
    with TrialLog(path) as log:
        for i, (source, ok) in enumerate([("sa", True), ("sa", False), ("multifingan", True)]):
            log.append(_record(i, source, "box", success=ok))
        log.append(_record(3, "sa", "box", success=False, failed_stage="aborted",
                           reason="stopped by SIGINT before planning"))
    app = _load_app()
    assert app.main(["--log", str(path), "--plots", str(tmp_path / "plots")]) == 0
    out = capsys.readouterr().out
    assert "sa / primitives: 3 trials, ids 1-2, 4" in out
    assert "multifingan / primitives: 1 trials, ids 3" in out
    for name in ("success_by_source_and_set", "grasp_quality", "stage_times"):
        png = tmp_path / "plots" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
    with (tmp_path / "trials_report.csv").open() as f:
        total = [r for r in csv.DictReader(f) if r["mode"] == "sa/oracle/sim"]
    assert total[0]["n"] == "2"  # the aborted trial is no verdict
    assert app.main(["--log", str(path), "--source", "sa"]) == 0
    assert (tmp_path / "trials_report_source-sa.csv").is_file()
    assert (tmp_path / "trials_report.csv").is_file()  # the unfiltered report is kept


def test_report_app_missing_log_exits_2(tmp_path):
    run = subprocess.run([sys.executable, str(APP), "--log", str(tmp_path / "none.sqlite")],
                         capture_output=True, text=True, cwd=REPO_ROOT, timeout=60)
    assert run.returncode == 2
    assert "no trial log" in run.stderr and not (tmp_path / "none.sqlite").exists()


_V1_TRIALS = """CREATE TABLE trials (
    id INTEGER PRIMARY KEY AUTOINCREMENT, started_at TEXT NOT NULL, logged_at TEXT NOT NULL,
    object_name TEXT NOT NULL, object_set TEXT NOT NULL, split TEXT,
    grasp_source TEXT NOT NULL, seed INTEGER NOT NULL, scenario_name TEXT NOT NULL,
    scenario_hash TEXT NOT NULL, code_revision TEXT NOT NULL,
    success INTEGER NOT NULL CHECK (success IN (0, 1)), failed_stage TEXT, reason TEXT,
    stage_times TEXT NOT NULL, chosen_grasp TEXT, chosen_index INTEGER, epsilon REAL,
    interpenetration REAL, num_candidates INTEGER NOT NULL,
    oracle_perception INTEGER NOT NULL CHECK (oracle_perception IN (0, 1)),
    hardware INTEGER NOT NULL CHECK (hardware IN (0, 1)), extra TEXT NOT NULL)"""


def test_a_version_1_log_is_migrated_and_keeps_its_trials(tmp_path):
    path = tmp_path / "v1.sqlite"
    conn = sqlite3.connect(path)
    conn.execute(_V1_TRIALS)
    conn.execute("""CREATE TABLE trajectories (
        trial_id INTEGER PRIMARY KEY REFERENCES trials (id) ON DELETE CASCADE,
        codec TEXT NOT NULL, samples INTEGER NOT NULL, dof INTEGER NOT NULL, t_start REAL,
        t_end REAL, t_order INTEGER NOT NULL, q_order INTEGER NOT NULL, t_data BLOB NOT NULL,
        q_data BLOB NOT NULL)""")
    conn.execute("INSERT INTO trials (started_at, logged_at, object_name, object_set, "
                 "grasp_source, seed, scenario_name, scenario_hash, code_revision, success, "
                 "stage_times, num_candidates, oracle_perception, hardware, extra) VALUES "
                 "('t', 't', 'box', 'primitives', 'sa', 0, 's', 'h', 'r', 1, '{}', 5, 0, 0, "
                 "'{}')")
    conn.execute("PRAGMA user_version = 1")
    conn.commit()
    conn.close()
    with TrialLog(path) as log:
        (old,) = log.trials()
        assert old.object_name == "box" and old.mu is None and old.force_closure is None
        log.append(_record(force_closure=False, mu=0.7))
        new = log.trials()[-1]
        assert new.force_closure is False and new.mu == 0.7
        assert [r.id for r in log.trials(force_closure=False)] == [new.id]
    assert sqlite3.connect(path).execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION


def test_a_version_2_log_gets_its_series_columns_from_extra(tmp_path):
    from trial.series import finished_trials

    path = tmp_path / "v2.sqlite"
    conn = sqlite3.connect(path)
    conn.execute(_V1_TRIALS)
    conn.execute("ALTER TABLE trials ADD COLUMN force_closure INTEGER")
    conn.execute("ALTER TABLE trials ADD COLUMN mu REAL")
    conn.execute("""CREATE TABLE trajectories (
        trial_id INTEGER PRIMARY KEY REFERENCES trials (id) ON DELETE CASCADE,
        codec TEXT NOT NULL, samples INTEGER NOT NULL, dof INTEGER NOT NULL, t_start REAL,
        t_end REAL, t_order INTEGER NOT NULL, q_order INTEGER NOT NULL, t_data BLOB NOT NULL,
        q_data BLOB NOT NULL)""")
    for extra, stage in (('{"series": {"key": "abc", "k": 4}, "arm_moved": true}', None),
                         ('{"series": {"key": "abc", "k": 5}}', "aborted"),
                         ('{"arm_moved": false}', None)):
        conn.execute("INSERT INTO trials (started_at, logged_at, object_name, object_set, "
                     "grasp_source, seed, scenario_name, scenario_hash, code_revision, "
                     "success, failed_stage, stage_times, num_candidates, oracle_perception, "
                     "hardware, extra) VALUES ('t', 't', 'box', 'primitives', 'sa', 0, 's', "
                     "'h', 'r', 0, ?, '{}', 5, 0, 0, ?)", (stage, extra))
    conn.execute("PRAGMA user_version = 2")
    conn.commit()
    conn.close()
    with TrialLog(path) as log:
        rows = log.trials()
        assert [(r.series_key, r.series_k) for r in rows] == [("abc", 4), ("abc", 5),
                                                              (None, None)]
        assert rows[0].extra == {"arm_moved": True} and rows[2].extra == {"arm_moved": False}
        assert finished_trials(log, "abc") == {4: rows[0].id}  # the aborted one runs again
        log.append(_record(series_key="abc", series_k=6))
        assert finished_trials(log, "abc") == {4: rows[0].id, 6: log.trials()[-1].id}
    indexes = {r[0] for r in sqlite3.connect(path).execute(
        "SELECT name FROM sqlite_master WHERE type = 'index'")}
    assert "trials_by_series" in indexes
