"""A grasp source is one module: its name, options and factory registered together, carried as
a ``SourceSpec`` by the trial, its series key, its record and the apps' options. A third
source (``fixed_source.py`` beside this file, that one module and no other edit) runs through
the trial's source stage and the apps' option parsing. The series keys of logs written before
the sources had options of their own stay what they were (``--resume`` finds their trials)."""

from __future__ import annotations

import importlib
import sys

import pytest

from apps import benchmark as benchmark_app
from apps import run_grasp_trial as trial_app
from apps import sample_grasps as sample_app
from station.scenario import load_scenario
from trial.grasp_sources import (
    MultiFinGanOptions,
    SaOptions,
    SourceContext,
    SourceSpec,
    grasp_source_names,
    make_grasp_source,
)
from trial.grasp_sources import base as registry
from trial.grasp_sources.arguments import source_spec_from_args
from trial.inputs import InputError
from trial.log import TrialLog
from trial.run import TrialConfig
from trial.series import SeriesConfig, run_series


@pytest.fixture
def fixed(monkeypatch):
    """``fixed_source`` imported afresh, its source registered for this test only."""
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    sys.modules.pop("fixed_source", None)
    module = importlib.import_module("fixed_source")
    yield module
    sys.modules.pop("fixed_source", None)


def _mf(checkpoint=None, grasps=None) -> TrialConfig:
    return TrialConfig(SourceSpec("multifingan", MultiFinGanOptions(checkpoint, grasps)))


def test_series_keys_are_those_of_logs_written_before_sources_had_their_own_options():
    """Values computed with the code before the change, for the same settings."""
    assert SeriesConfig().key() == "39def2a8eddcd9c6"
    assert SeriesConfig("no_camera", trials=3,
                        trial=TrialConfig(oracle_perception=True)).key() == "50b303c4b5ad6152"
    assert SeriesConfig("default", "random", "ycb", "test", None, 20, 3, TrialConfig(
        SourceSpec("sa", SaOptions(2000)))).key() == "6f107fb9563e10aa"
    assert SeriesConfig("default", "random", "ycb", "test", None, 20, 3,
                        _mf()).key() == "25c4898d6c72fce6"
    assert SeriesConfig("default", "011_banana", "ycb", "test", True, 5, 0, _mf(
        "models/checkpoints/multifingan.pt", 60)).key() == "7bf368e00b28d78e"
    assert SeriesConfig(trials=50).key() == SeriesConfig().key()  # a series can be extended


def test_the_apps_turn_each_sources_options_into_its_spec():
    args = trial_app._parse(["--grasp-source", "multifingan", "--grasps", "60",
                             "--checkpoint", "m.pt"])
    assert source_spec_from_args(args.grasp_source, args) == SourceSpec(
        "multifingan", MultiFinGanOptions("m.pt", 60))
    args = trial_app._parse(["--sa-iterations", "300"])
    assert source_spec_from_args(args.grasp_source, args) == SourceSpec("sa", SaOptions(300))
    assert source_spec_from_args("sa", trial_app._parse([])) == SourceSpec("sa")
    # An app's own default of an option (sample_grasps: 110 grasps per view), not an error
    # for another source.
    args = sample_app._parse(["--source", "multifingan", "--object", "x", "--out", "g.json"])
    spec = source_spec_from_args("multifingan", args, defaults=sample_app.SOURCE_DEFAULTS)
    assert spec.options == MultiFinGanOptions(grasps=110)
    args = sample_app._parse(["--source", "sa", "--object", "x", "--out", "g.json"])
    assert source_spec_from_args("sa", args, defaults=sample_app.SOURCE_DEFAULTS).options \
        == SaOptions()
    with pytest.raises(InputError, match="unknown grasp source 'graspit'; valid: multifingan"):
        source_spec_from_args("graspit", args)


def test_a_new_source_module_is_one_of_the_apps_sources(fixed, tmp_path, capsys):
    assert grasp_source_names() == ("fixed", "multifingan", "sa")
    base = ["--log", str(tmp_path / "t.sqlite"), "--scenario", "no_camera",
            "--oracle-perception"]
    args = trial_app._parse([*base, "--grasp-source", "fixed", "--fixed-count", "3"])
    *_, spec = trial_app._checked(args)
    assert spec == SourceSpec("fixed", fixed.FixedOptions(3))
    assert trial_app._checked(trial_app._parse([*base, "--grasp-source", "fixed"]))[-1] \
        == SourceSpec("fixed", fixed.FixedOptions())
    for argv, message in (
            (["--fixed-count", "3"], "--fixed-count is for the fixed source, not 'sa'"),
            (["--grasp-source", "fixed", "--sa-iterations", "9"],
             "--sa-iterations is for the sa source, not 'fixed'"),
            (["--grasp-source", "fixed", "--fixed-count", "0"],
             "--fixed-count must be >= 1, got 0")):
        assert trial_app.main([*base, *argv]) == 2
        assert capsys.readouterr().err == f"error: {message}\n"
    assert not (tmp_path / "t.sqlite").exists()
    with pytest.raises(SystemExit):
        trial_app._parse(["--help"])
    shown = " ".join(capsys.readouterr().out.split())
    assert "--fixed-count FIXED_COUNT candidates the fixed source returns (default: 1)" in shown
    # The benchmark takes it as a source with its options; sample_grasps as a --source.
    config = benchmark_app._config(benchmark_app._parse(
        ["--sources", "fixed,sa", "--fixed-count", "2", "--sa-iterations", "50"]))
    assert config.sources == ("fixed", "sa")
    assert config.spec_of("fixed") == SourceSpec("fixed", fixed.FixedOptions(2))
    assert config.spec_of("sa") == SourceSpec("sa", SaOptions(50))
    assert config.key_fields()["fixed_count"] == 2
    assert sample_app._parse(["--source", "fixed", "--object", "x", "--out", "g.json"]).source \
        == "fixed"


def test_a_new_source_module_runs_through_the_trials_source_stage(fixed, tmp_path):
    """Made by name and options with the shared context, then in a trial (oracle perception,
    no camera): its candidates are the trial's, the evaluation drops them (below the table),
    and the record and the series key carry its name and options."""
    spec = SourceSpec("fixed", fixed.FixedOptions(2))
    made = make_grasp_source(spec, SourceContext(seed=3))
    assert made.generate(None).X_OH.shape == (2, 4, 4) and made.seed == 3
    trial = TrialConfig(spec, oracle_perception=True)
    config = SeriesConfig("no_camera", trials=1, seed=4, trial=trial)
    with TrialLog(tmp_path / "trials.sqlite") as log:
        (outcome,) = list(run_series(load_scenario("no_camera"), config, log))
        (row,) = log.trials()
    result = outcome.result
    assert result.candidates.metadata == {"seed": 4} and len(result.candidates.X_OH) == 2
    assert row.grasp_source == "fixed" and row.num_candidates == 2
    assert row.failed_stage == "evaluation" and "below the table" in row.reason
    assert row.extra["fixed_count"] == 2 and "sa_iterations" not in row.extra
    assert row.series_key == config.key()
    assert config.key() != SeriesConfig("no_camera", trials=1, seed=4, trial=TrialConfig(
        SourceSpec("fixed", fixed.FixedOptions(3)), oracle_perception=True)).key()


def test_a_source_given_to_the_trial_is_the_one_it_runs_and_logs(fixed, tmp_path):
    """``run_trial`` (through the series) with a source instance: its candidates, its name in
    the record, none of the configured source's settings."""
    source = fixed.FixedSource(fixed.FixedOptions(1), SourceContext(seed=11))
    config = SeriesConfig("no_camera", trials=1, trial=TrialConfig(oracle_perception=True))
    with TrialLog(tmp_path / "trials.sqlite") as log:
        (outcome,) = list(run_series(load_scenario("no_camera"), config, log, source=source))
        (row,) = log.trials()
    assert outcome.result.candidates.metadata == {"seed": 11}
    assert row.grasp_source == "fixed" and row.num_candidates == 1
    assert "sa_iterations" not in row.extra and "fixed_count" not in row.extra
