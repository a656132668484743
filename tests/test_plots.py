"""Every PNG the project's reports write reads: titles, labels, tick labels and legends inside
the canvas with 1 and with 40 objects, no layout warning, counts on integer ticks, one colour
per source with a legend."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
from matplotlib.figure import Figure  # noqa: E402

from cell.paths import REPO_ROOT  # noqa: E402

sys.path.insert(0, str(REPO_ROOT / "tests" / "experiment"))
from fake_units import fake_record  # noqa: E402

COUNT_LABEL = "number of"
"""A y label starting with this is a count: its ticks must be integers."""


@pytest.fixture
def checked_figures(monkeypatch):
    """Every figure saved is checked before it is written; {file name: figure facts}."""
    checked: dict[str, dict] = {}
    original = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        self.canvas.draw()
        renderer = self.canvas.get_renderer()
        name = Path(str(fname)).name
        if kwargs.get("bbox_inches") != "tight":  # else the saved area is the drawn one
            drawn = self.get_tightbbox(renderer)
            w, h = self.get_size_inches()
            assert drawn.x0 >= -0.02 and drawn.y0 >= -0.02 and drawn.x1 <= w + 0.02 \
                and drawn.y1 <= h + 0.02, f"{name}: drawn at {drawn} outside the {w}x{h} canvas"
        for ax in self.axes:
            if ax.get_ylabel().startswith(COUNT_LABEL):
                low, high = ax.get_ylim()
                ticks = [t for t in ax.get_yticks() if low <= t <= high]
                assert all(float(t).is_integer() for t in ticks), f"{name}: ticks {ticks}"
        checked[name] = {
            "titles": [ax.get_title() for ax in self.axes] + [
                self._suptitle.get_text() if self._suptitle else ""],
            "legends": [ax.get_legend() is not None for ax in self.axes]}
        return original(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return checked


def _trial_rows(objects: int):
    """Logged trials of two sources on ``objects`` objects, as ``trial.log.TrialRow``."""
    rows = []
    for k in range(objects):
        for source in ("multifingan", "sa"):
            held = (k + (source == "sa")) % 3 != 0
            rows.append(SimpleNamespace(
                id=len(rows) + 1, object_name=f"object_{k:02d}_with_a_long_name",
                object_set=("ycb", "egad")[k % 2], split="test", grasp_source=source,
                oracle_perception=False, hardware=False, success=held,
                failed_stage=None if held else "judge", reason=None,
                epsilon=0.05 + 0.01 * (k % 5), interpenetration=1e-7 * (k % 3),
                force_closure=True, stage_times={
                    "perception": 0.5, "completion": 0.02, "grasp_source": 0.3 + k * 0.01,
                    "evaluation": 1.2, "planning": 0.8 + (k % 4), "execution": 20.0,
                    "judge": 2e-5}, extra={}))
    return rows


@pytest.mark.parametrize("objects", [1, 40])
def test_the_trial_report_plots_read(tmp_path, checked_figures, objects):
    from trial.report_plots import write_report_plots

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        written = write_report_plots(_trial_rows(objects), tmp_path)
    assert {p.name for p in written} == set(checked_figures) == {
        "success_by_source_and_set.png", "grasp_quality.png", "stage_times.png"}
    for name, facts in checked_figures.items():
        assert any(facts["titles"]), f"{name} has no title"
        assert any(facts["legends"]), f"{name}: two sources and no legend"


@pytest.mark.parametrize("objects", [1, 40])
def test_the_benchmark_report_plots_read(tmp_path, checked_figures, objects):
    from experiment import BenchmarkConfig, write_report
    from experiment.config import Unit

    config = BenchmarkConfig(sets=("egad", "ycb"))
    records = [fake_record(Unit(("egad", "ycb")[k % 2], f"object_{k:02d}_with_a_long_name",
                                "test", pose, source), config, eps=0.1 + 0.01 * k)
               for k in range(objects) for pose in range(2) for source in ("multifingan", "sa")]
    rows = [SimpleNamespace(**vars(r), id=i) for i, r in enumerate(records)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, written = write_report(rows, tmp_path)
    pngs = {p.name for p in written if p.suffix == ".png"}
    assert pngs >= {"fig5_histograms.png", "success_grid.png"} and pngs <= set(checked_figures)
    for name in pngs:
        assert any(checked_figures[name]["titles"]), f"{name} has no title"
    assert any(checked_figures["fig5_histograms.png"]["legends"])
    assert np.all([(tmp_path / n).stat().st_size > 0 for n in pngs])


def _program(folder: str, name: str):
    import importlib.util

    path = REPO_ROOT / folder / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"program_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("splits", [1, 3])
def test_the_dataset_cards_class_histogram_reads(tmp_path, checked_figures, splits):
    from grasp_data.card import class_histogram

    rng = np.random.default_rng(splits)
    totals = {s: rng.integers(0, 4000, 7) for s in ("train", "val", "test")[:splits]}
    totals[next(iter(totals))][3] = 0  # an empty class
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        class_histogram(totals, tmp_path / "class_histogram.png")
    facts = checked_figures["class_histogram.png"]
    assert any(facts["titles"]) and any(facts["legends"])


@pytest.mark.parametrize("epochs", [1, 40])
def test_the_training_curves_read(tmp_path, checked_figures, epochs):
    import csv

    keys = ["epoch", "lr", "classification", "critic", "contact", "interpenetration",
            "val_top_epsilon", "val_force_closure", "val_class_f1", "seconds"]
    path = tmp_path / "train_log.csv"
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, keys)
        writer.writeheader()
        for e in range(1, epochs + 1):
            writer.writerow({k: e if k == "epoch" else 1.0 / (e + 1) for k in keys})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = _program("apps", "train_multifingan")._curves(path)
    assert out.name in checked_figures and any(checked_figures[out.name]["titles"])


@pytest.mark.parametrize("objects", [1, 40])
def test_the_table_one_histograms_read(tmp_path, checked_figures, objects):
    rows = [{"mf_eps10": 0.1 + 0.01 * k, "sa_eps10": 0.08, "mf_int10": 0.2, "sa_int10": 0.3 * k}
            for k in range(objects)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _program("benchmarks", "bench_multifingan")._histograms(rows, tmp_path / "fig5.png")
    facts = checked_figures["fig5.png"]
    assert any(facts["titles"]) and all(facts["legends"])


@pytest.mark.parametrize("grasps", [0, 1, 200])
def test_the_grasp_data_audits_plot_reads(tmp_path, checked_figures, grasps):
    from grasp_data.audit_plot import write_audit_plot
    from grasp_data.audit_report import audit_report, failure_category

    classes = ("small_wrap", "medium_wrap", "large_wrap", "power_sphere", "precision_sphere",
               "precision_grasp", "pinch")
    reasons = (None, "lift: dropped (0 hand links touch it, < 2)", "no_reachable_grasp (...)",
               "return: slipped (0.041 m in the hand > 0.03 m)")
    rows = []
    for k in range(grasps):
        reason = reasons[k % 4]
        stage = None if reason is None else ("planning" if reason.startswith("no_") else "judge")
        rows.append({"class_name": classes[k % 7], "approach": ("above", "side")[k % 2],
                     "set": ("ycb", "egad")[k % 2], "family": f"family_{k % 30}",
                     "epsilon_bin": f"eps {k % 4}", "palm": ("palm contact", "no palm")[k % 2],
                     "settle": ("stayed (< 5 deg)", "tipped (>= 5 deg)")[k % 3 == 0],
                     "stratum": f"{classes[k % 7]} / {('above', 'side')[k % 2]}",
                     "success": stage is None, "failed_stage": stage, "reason": reason,
                     "category": failure_category(stage, reason), "judge_phase": None,
                     "planning_phase": None, "wall_s": 40.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_audit_plot(audit_report(rows, "val", "key"), tmp_path / "report.png")
    assert checked_figures["report.png"]["titles"][-1].startswith("physics audit")
