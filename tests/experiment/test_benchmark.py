"""The benchmark experiment: its units pair the sources, the runner logs every finished unit
once (resume after kill -9, local processes, Ray tasks with their own seeds), the report's
statistics are the textbook ones, and one real unit runs end to end through the app."""

from __future__ import annotations

import importlib.util
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from dataclasses import replace

import numpy as np
import pytest

from cell.paths import REPO_ROOT
from experiment import (
    BenchmarkConfig,
    BenchmarkError,
    benchmark_rows,
    build_report,
    list_units,
    run_benchmark,
)
from trial.grasp_sources import MultiFinGanOptions, SaOptions, SourceSpec
from trial.log import TrialLog

sys.path.insert(0, str(REPO_ROOT / "tests" / "experiment"))
from fake_units import SLEEP_ENV, failing_unit, fake_record, fake_unit  # noqa: E402

PRIMITIVES = BenchmarkConfig(sources=("multifingan", "sa"), sets=("primitives",), poses=2,
                             names=("box_5x5x5", "sphere_r4", "cylinder_r3_h10"))


def _quiet(_line: str) -> None:
    pass


def test_units_pair_the_sources_and_ablations_run_on_egad_only():
    units = list_units(PRIMITIVES)
    assert len(units) == 3 * 2 * 2
    assert [u.source for u in units[:4]] == ["multifingan", "sa", "multifingan", "sa"]
    pairs = {}
    for u in units:
        pairs.setdefault((u.object_name, u.pose), set()).add(u.seed(PRIMITIVES))
    assert all(len(seeds) == 1 for seeds in pairs.values())  # one seed per (object, pose)
    config = BenchmarkConfig(sets=("primitives",), poses=1, names=("box_5x5x5",),
                             ablations=(("no_contact", "x.pt"),))
    assert {u.source for u in list_units(config)} == {"multifingan", "sa"}
    assert config.spec_of("multifingan:no_contact") == SourceSpec(
        "multifingan", MultiFinGanOptions(checkpoint="x.pt"))
    with pytest.raises(BenchmarkError, match="no ablation or variant checkpoint named 'other'"):
        config.spec_of("multifingan:other")


def test_variants_run_on_every_set_beside_the_full_model():
    config = BenchmarkConfig(sets=("primitives",), poses=1, names=("box_5x5x5",),
                             variants=(("untrained", "u.pt"),),
                             ablations=(("no_contact", "x.pt"),))
    assert [u.source for u in list_units(config)] == ["multifingan", "sa",
                                                      "multifingan:untrained"]
    assert config.spec_of("multifingan:untrained").options.checkpoint == "u.pt"
    assert config.key() == BenchmarkConfig(sets=("primitives",)).key()  # adds units only
    with pytest.raises(BenchmarkError, match="untrained given more than once"):
        BenchmarkConfig(variants=(("untrained", "u.pt"),), ablations=(("untrained", "v.pt"),))


def test_the_settings_key_ignores_what_only_adds_units():
    base = BenchmarkConfig()
    assert BenchmarkConfig(poses=5, objects=3, names=("a",)).key() == base.key()
    assert BenchmarkConfig(views=3).key() != base.key()
    assert BenchmarkConfig(options=(SourceSpec("sa", SaOptions(100)),)).key() != base.key()


def test_a_units_source_runs_with_the_options_given_for_it():
    mf = SourceSpec("multifingan", MultiFinGanOptions(checkpoint="m.pt"))
    config = BenchmarkConfig(grasps=20, options=(SourceSpec("sa", SaOptions(300)), mf),
                             variants=(("untrained", "u.pt"),))
    assert config.spec_of("sa") == SourceSpec("sa", SaOptions(300))
    assert config.spec_of("multifingan") == mf  # the trial's own grasp count (its one view)
    assert config.table_one_spec("multifingan").options == MultiFinGanOptions("m.pt", 20)
    assert config.table_one_spec("sa") == config.spec_of("sa")  # SA: no count per view
    assert config.table_one_spec("multifingan:untrained").options == MultiFinGanOptions("u.pt",
                                                                                         20)
    assert BenchmarkConfig().spec_of("sa") == SourceSpec("sa")  # not given: the defaults
    with pytest.raises(BenchmarkError, match="options given twice"):
        BenchmarkConfig(options=(SourceSpec("sa"), SourceSpec("sa", SaOptions(5))))
    with pytest.raises(BenchmarkError, match="grasps is the benchmark's own setting"):
        BenchmarkConfig(options=(SourceSpec("multifingan", MultiFinGanOptions(grasps=5)),))


def test_the_settings_key_of_runs_logged_before_sources_had_their_own_options():
    """The keys (values computed before the sources' options moved into their modules) stay
    the same, so a run logged then resumes."""
    assert BenchmarkConfig(objects_root="/abs/objects").key_fields() == {
        "checkpoint": None, "grasps": 110, "objects_root": "/abs/objects", "physics_trial": True,
        "sa_iterations": None, "scenario": "default", "seed": 0, "split": "test", "views": 5}
    assert BenchmarkConfig(objects_root="/abs/objects").key() == "00b86161a13516ed"
    options = (SourceSpec("sa", SaOptions(100)),
               SourceSpec("multifingan", MultiFinGanOptions(checkpoint="/abs/m.pt")))
    assert BenchmarkConfig(objects_root="/abs/objects", options=options,
                           grasps=7).key() == "408c1557a8ee6e4c"


def _keys(path):
    with TrialLog(path) as log:
        return [r.extra["benchmark"]["key"] for r in benchmark_rows(log)]


def test_a_run_logs_each_unit_once_and_resume_adds_only_new_ones(tmp_path):
    log = tmp_path / "trials.sqlite"
    config = BenchmarkConfig(sets=("primitives",), poses=1, names=PRIMITIVES.names)
    run = run_benchmark(config, log, workers=1, unit_fn=fake_unit, progress=_quiet)
    assert (run.units, run.already, run.finished) == (6, 0, 6)
    with pytest.raises(BenchmarkError, match="pass --resume"):
        run_benchmark(config, log, workers=1, unit_fn=fake_unit, progress=_quiet)
    more = BenchmarkConfig(sets=("primitives",), poses=2, names=PRIMITIVES.names)
    run = run_benchmark(more, log, workers=1, resume=True, unit_fn=fake_unit, progress=_quiet)
    assert (run.already, run.finished) == (6, 6)
    keys = _keys(log)
    assert len(keys) == len(set(keys)) == 12
    other = BenchmarkConfig(sets=("primitives",), poses=2, names=PRIMITIVES.names, views=1)
    with pytest.raises(BenchmarkError, match="other settings .settings that differ: views 5 "
                                             "there, 1 now"):
        run_benchmark(other, log, workers=1, resume=True, unit_fn=fake_unit, progress=_quiet)


def test_a_misspelt_object_name_is_refused_with_the_closest_names(tmp_path):
    config = BenchmarkConfig(sets=("primitives",), names=("box_5x5x6", "cylinder_r3_h15"))
    with pytest.raises(BenchmarkError, match="box_5x5x6: did you mean box_5x5x5"):
        run_benchmark(config, tmp_path / "t.sqlite", unit_fn=fake_unit, progress=_quiet)
    assert not (tmp_path / "t.sqlite").exists()  # refused before the log is made


def test_a_unit_that_raises_is_not_logged_and_runs_again_on_resume(tmp_path):
    log = tmp_path / "trials.sqlite"
    lines = []
    one = replace(PRIMITIVES, names=PRIMITIVES.names[:1])  # 2 sources x 2 poses: 4 processes
    run = run_benchmark(one, log, workers=2, unit_fn=failing_unit, progress=lines.append)
    assert run.finished == 2 and len(run.failed) == 2  # pose 1 raises, in worker processes
    assert all("a unit's bug" in error for _, error in run.failed)
    assert any("ERROR" in line and "RuntimeError: a unit's bug" in line for line in lines)
    assert any("ETA" in line for line in lines)
    run = run_benchmark(one, log, workers=2, resume=True, unit_fn=fake_unit, progress=_quiet)
    assert (run.already, run.finished, run.failed) == (2, 2, [])
    with TrialLog(log) as trial_log:
        pids = {r.extra["benchmark"]["pid"] for r in benchmark_rows(trial_log)}
    assert os.getpid() not in pids  # the units ran in worker processes


def test_kill_9_then_resume_keeps_every_finished_unit_once(tmp_path):
    log = tmp_path / "trials.sqlite"
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(REPO_ROOT / "tests" / "experiment")!r})
        from experiment import BenchmarkConfig, run_benchmark
        from fake_units import fake_unit
        config = BenchmarkConfig(sets=("primitives",), poses=2, names={PRIMITIVES.names!r})
        run_benchmark(config, {str(log)!r}, workers=1, unit_fn=fake_unit)
    """)
    env = {**os.environ, SLEEP_ENV: "0.4"}
    process = subprocess.Popen([sys.executable, "-c", script], cwd=REPO_ROOT, env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if log.exists() and len(_keys(log)) >= 4:
            break
        time.sleep(0.1)
    assert process.poll() is None, process.stderr.read().decode()
    process.send_signal(signal.SIGKILL)
    process.wait()
    before = _keys(log)
    assert 4 <= len(before) < 12
    run = run_benchmark(PRIMITIVES, log, workers=1, resume=True, unit_fn=fake_unit,
                        progress=_quiet)
    after = _keys(log)
    assert run.already == len(before) and run.finished == 12 - len(before)
    assert len(after) == len(set(after)) == 12 and set(before) <= set(after)


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed")
def test_units_run_as_ray_tasks_with_their_own_seeds(tmp_path):
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join(
                 [str(REPO_ROOT / "tests" / "experiment"), str(REPO_ROOT)])}})
    try:
        log = tmp_path / "trials.sqlite"
        run = run_benchmark(PRIMITIVES, log, ray_address="local", unit_fn=fake_unit,
                            progress=_quiet)
    finally:
        ray.shutdown()
    assert run.finished == 12 and not run.failed
    with TrialLog(log) as trial_log:
        rows = benchmark_rows(trial_log, PRIMITIVES)
    assert len(rows) == 12
    for row in rows:
        assert row.seed == PRIMITIVES.seed + row.extra["benchmark"]["unit"]["pose"]
    assert os.getpid() not in {r.extra["benchmark"]["pid"] for r in rows}


class _Row:
    """A logged unit as ``build_report`` reads it."""

    def __init__(self, record, trial_id):
        self.__dict__.update(vars(record))
        self.id = trial_id


def _rows(records):
    return [_Row(r, i) for i, r in enumerate(records)]


def test_the_report_tests_are_the_textbook_ones():
    from experiment.config import Unit

    config = BenchmarkConfig(sets=("egad",), poses=1)
    records = []
    for k in range(6):  # MF's epsilon above SA's on every pair
        for source, eps in (("multifingan", 0.2 + 0.01 * k), ("sa", 0.1)):
            unit = Unit("egad", f"egad_{k}", "test", 0, source)
            records.append(fake_record(unit, config, success=True, eps=eps))
    for k in range(10):  # physics: MF 9 of 10, SA 3 of 10
        for source, wins in (("multifingan", 9), ("sa", 3)):
            unit = Unit("egad", f"egad_{k}", "test", 1, source)
            record = fake_record(unit, config, success=k < wins)
            record.extra["benchmark"]["quality"]["status"] = "no usable view"
            records.append(record)
    report = build_report(_rows(records))
    vs = report["table_one"]["egad"]["multifingan"]["vs_sa"]
    assert vs["pairs"] == 6
    assert vs["p_eps_greater"] == pytest.approx(1 / 2 ** 6)  # exact signed-rank, all positive
    assert vs["p_int_less"] is None  # equal on every pair: no test
    mf = report["table_three"]["multifingan"]
    assert (mf["overall"]["successes"], mf["overall"]["trials"]) == (15, 16)
    # Fisher one-sided: P(X >= 15) for X ~ hypergeometric(32 units, 18 successes, 16 drawn).
    total, wins, drawn = 32, 15 + 9, 16
    p = sum(math.comb(wins, x) * math.comb(total - wins, drawn - x)
            for x in range(15, drawn + 1)) / math.comb(total, drawn)
    assert mf["fisher_p_greater_than_sa"] == pytest.approx(p)
    low, high = mf["overall"]["wilson95"]
    assert low < 15 / 16 < high
    goals = report["goals"]
    assert goals["egad: epsilon above SA (p < 0.05)"]["met"]
    assert not goals["egad: sampling >= 30x faster than SA"]["met"]  # equal fake times
    assert goals["physics success >= 80%"]["met"]
    assert report["no_usable_view"] == {"multifingan": 10, "sa": 10}


def test_the_report_splits_executed_grasps_by_approach_and_grip():
    from experiment.config import Unit

    config = BenchmarkConfig(sets=("egad",), poses=1)
    down = np.diag([1.0, -1.0, -1.0, 1.0])  # approach axis straight down
    side = np.eye(4)[[1, 2, 0, 3]].T  # approach axis along world x
    records = []
    for k, (X_OH, success, links, closure) in enumerate(
            [(down, True, 3, True), (down, False, 0, True), (down, False, 0, False),
             (side, True, 4, True), (side, True, 2, False)]):
        unit = Unit("egad", f"egad_{k}", "test", 0, "multifingan")
        record = fake_record(unit, config, success=success)
        record.chosen_grasp = {"X_OH": X_OH.tolist(), "X_WO_estimate": np.eye(4).tolist()}
        record.force_closure = closure
        record.extra["judge"] = {"phases": {"close": {"hand_links": links}}}
        records.append(record)
    unit = Unit("egad", "egad_9", "test", 0, "multifingan")
    records.append(fake_record(unit, config, success=False))  # nothing executed: left out
    e = build_report(_rows(records))["executed"]["multifingan"]
    assert e["executed"] == 5
    assert (e["from_above"]["trials"], e["from_above"]["successes"]) == (3, 1)
    assert (e["from_side"]["trials"], e["from_side"]["successes"]) == (2, 2)
    assert e["grip_links_median"] == 2.0
    assert (e["grip_touching_nothing"], e["grip_touching_nothing_successes"]) == (2, 0)
    assert (e["force_closure"]["trials"], e["force_closure"]["successes"]) == (3, 2)


def test_one_real_unit_through_the_app_writes_the_report(tmp_path, capsys):
    """The app on one primitive with Multi-FinGAN: 2 views x 20 grasps evaluated on the true
    mesh, then the physics trial; the report and the trial log agree."""
    from trial.stats import success_table

    spec = importlib.util.spec_from_file_location("benchmark_app",
                                                  REPO_ROOT / "apps" / "benchmark.py")
    app = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(app)
    out = tmp_path / "bench"
    code = app.main(["--sources", "multifingan", "--sets", "primitives", "--names",
                     "cylinder_r4_h15", "--poses", "1", "--views", "2", "--grasps", "20",
                     "--workers", "1", "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    with TrialLog(out / "trials.sqlite") as log:
        (row,) = log.trials()
    quality = row.extra["benchmark"]["quality"]
    assert quality["status"] == "ok" and quality["grasps"] == 40
    assert np.isfinite(quality["eps10"]) and quality["sample_s"] > 0
    assert quality["table"]["grasps"] == 40 and 0 <= quality["table"]["feasible"] <= 40
    assert quality["shape"]["n"] == 40 and len(quality["shape"]["palm_gap_mm"]) == 40
    settings = row.extra["benchmark"]["settings"]
    assert (settings["views"], settings["grasps_per_view"]) == (2, 20)
    assert settings["checkpoint_epochs"] is not None
    assert row.failed_stage != "not_run" and "planning" in row.stage_times
    report = (out / "report.md").read_text()
    assert "## Table I" in report and "| primitives | multifingan | 1 (1) |" in report
    assert "## Table I as the trial filters" in report and "## Grasp shapes" in report
    assert f"`{settings['checkpoint']}`" in report
    assert (out / "fig5_histograms.png").stat().st_size > 0
    (entry,) = [e for e in success_table([row], by=("grasp_source",)) if not e.is_total]
    assert entry.n == 1 and entry.successes == int(row.success)
    assert "primitives/cylinder_r4_h15/pose0/multifingan" in printed
