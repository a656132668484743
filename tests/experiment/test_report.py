"""The benchmark report: goals that a source beats SA are met only at one-sided p < 0.05 (the
margin's score test is checked against the restricted likelihood), both Table I's are there,
each source's settings are listed and the grasps' shapes are pooled over units."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from cell.paths import REPO_ROOT
from experiment import BenchmarkConfig, build_report, write_report
from experiment.config import Unit
from experiment.report_goals import margin_p

sys.path.insert(0, str(REPO_ROOT / "tests" / "experiment"))
from fake_units import fake_record  # noqa: E402

MARGIN_GOAL = "physics success >= 15 points above SA (p < 0.05)"


class _Row:
    """A logged unit as ``build_report`` reads it."""

    def __init__(self, record, trial_id):
        self.__dict__.update(vars(record))
        self.id = trial_id


def _rows(records):
    return [_Row(r, i) for i, r in enumerate(records)]


def _physics(mf_wins: int, sa_wins: int, units: int, config=BenchmarkConfig(sets=("egad",))):
    records = []
    for k in range(units):
        for source, wins in (("multifingan", mf_wins), ("sa", sa_wins)):
            records.append(fake_record(Unit("egad", f"egad_{k}", "test", 0, source), config,
                                       success=k < wins))
    return records


def _restricted_mle_p(x1, n1, x2, n2, margin):
    """The same test by brute force: the likelihood maximised over p2 with p1 = p2 + margin."""
    from scipy.stats import norm

    grid = np.linspace(max(0.0, -margin) + 1e-9, min(1.0, 1.0 - margin) - 1e-9, 200_001)
    p1 = grid + margin
    log_l = (x1 * np.log(p1) + (n1 - x1) * np.log1p(-p1) + x2 * np.log(grid)
             + (n2 - x2) * np.log1p(-grid))
    r2 = grid[np.argmax(log_l)]
    r1 = r2 + margin
    z = (x1 / n1 - x2 / n2 - margin) / math.sqrt(r1 * (1 - r1) / n1 + r2 * (1 - r2) / n2)
    return float(norm.sf(z))


@pytest.mark.parametrize("case", [(9, 10, 3, 10), (15, 16, 9, 16), (30, 40, 10, 40),
                                  (5, 20, 7, 12), (1, 1, 0, 1)])
def test_the_margin_test_is_the_restricted_likelihood_score_test(case):
    assert margin_p(*case, 0.15) == pytest.approx(_restricted_mle_p(*case, 0.15), abs=1e-4)
    x1, n1, x2, n2 = case
    pooled = (x1 + x2) / (n1 + n2)  # margin 0: the pooled two-proportion z test
    if 0 < pooled < 1:
        from scipy.stats import norm

        z = (x1 / n1 - x2 / n2) / math.sqrt(pooled * (1 - pooled) * (1 / n1 + 1 / n2))
        assert margin_p(*case, 0.0) == pytest.approx(float(norm.sf(z)))


def test_points_above_sa_is_not_met_at_p_above_alpha_even_when_the_rates_differ():
    goal = build_report(_rows(_physics(1, 0, 1)))["goals"][MARGIN_GOAL]
    assert not goal["met"]  # +100 points, but one trial each
    assert goal["p"] == pytest.approx(margin_p(1, 1, 0, 1, 0.15)) and goal["p"] >= 0.05
    assert "+100 points" in goal["figure"]
    goal = build_report(_rows(_physics(5, 3, 10)))["goals"][MARGIN_GOAL]
    assert not goal["met"] and goal["p"] >= 0.05  # +20 points on 10 trials each
    goal = build_report(_rows(_physics(30, 10, 40)))["goals"][MARGIN_GOAL]
    assert goal["met"] and goal["p"] < 0.05  # +50 points on 40 trials each


def test_above_sa_is_its_one_sided_fisher_test():
    from scipy.stats import fisher_exact

    above = "physics success above SA (one-sided Fisher p < 0.05)"
    for case, met in (((6, 4, 10), False), ((30, 10, 40), True)):
        goal = build_report(_rows(_physics(*case)))["goals"][above]
        x1, x2, n = case
        p = fisher_exact([[x1, n - x1], [x2, n - x2]], alternative="greater")[1]
        assert goal["p"] == pytest.approx(p) and goal["met"] == met


def test_epsilon_above_sa_needs_its_wilcoxon_p_and_the_goal_row_shows_it(tmp_path):
    config = BenchmarkConfig(sets=("egad",))
    records = [fake_record(Unit("egad", "egad_0", "test", 0, source), config, eps=eps)
               for source, eps in (("multifingan", 0.3), ("sa", 0.1))]
    report, _ = write_report(_rows(records), tmp_path)
    goal = report["goals"]["egad: epsilon above SA (p < 0.05)"]
    assert not goal["met"] and goal["p"] is None  # one pair: no test, whatever the means
    records = _physics(9, 3, 10)
    report, _ = write_report(_rows(records), tmp_path)
    text = (tmp_path / "report.md").read_text()
    assert "| goal | met | p | figure |" in text
    p = report["goals"][MARGIN_GOAL]["p"]
    assert f"| {MARGIN_GOAL} | {'yes' if p < 0.05 else '**no**'} | {p:.3g} |" in text


def test_both_table_ones_and_the_settings_are_in_the_report(tmp_path):
    config = BenchmarkConfig(sets=("egad",), views=5, grasps=110)
    records = []
    for k in range(6):
        for source, eps in (("multifingan", 0.2 + 0.01 * k), ("sa", 0.1)):
            records.append(fake_record(Unit("egad", f"egad_{k}", "test", 0, source), config,
                                       eps=eps))
    report, _ = write_report(_rows(records), tmp_path)
    trial = report["table_one_trial"]["egad"]["multifingan"]
    assert trial["feasible"] == 6 * 5 and trial["grasps"] == 6 * 10
    assert trial["eps10"][0] == pytest.approx(0.8 * np.mean([0.2 + 0.01 * k for k in range(6)]))
    assert trial["vs_sa"]["p_eps_greater"] == pytest.approx(1 / 2 ** 6)
    assert report["settings"]["sa"] == {"units": 6, "views": [5], "sa_iterations": [40_000],
                                        "sa_full_schedule": [True]}
    mf = report["settings"]["multifingan"]
    assert mf["checkpoint"] == ["models/checkpoints/x.pt"] and mf["checkpoint_epochs"] == [200]
    text = (tmp_path / "report.md").read_text()
    assert "## Table I as the trial filters" in text and "| egad | multifingan | 6 (6) | 30/60 |" \
        in text
    assert "| sa | 6 | 5 | one SA run (first view) | 40000 (full schedule) | — | — |" in text
    assert "| multifingan | 6 | 5 | 110 | — | `models/checkpoints/x.pt` | 200 |" in text


def _shape(approach, palm, classes, gaps):
    return {"n": sum(approach), "approach": approach, "palm_contact": palm,
            "classes": classes, "palm_gap_mm": gaps, "stats": {}}


def test_grasp_shapes_are_pooled_over_units_into_the_report(tmp_path):
    config = BenchmarkConfig(sets=("egad",))
    shapes = [_shape([2, 1, 0], 1, [3, 0, 0, 0, 0, 0, 0], [1.0, 2.0, 3.0]),
              _shape([0, 1, 1], 2, [0, 0, 0, 0, 0, 1, 1], [5.0, 9.0])]
    records = []
    for k, shape in enumerate(shapes):
        record = fake_record(Unit("egad", f"egad_{k}", "test", 0, "multifingan"), config)
        record.extra["benchmark"]["quality"]["shape"] = shape
        records.append(record)
    report, _ = write_report(_rows(records), tmp_path)
    pooled = report["shapes"]["multifingan"]
    assert (pooled["units"], pooled["n"]) == (2, 5)
    assert (pooled["from_above"], pooled["from_side"], pooled["from_below"]) == (0.4, 0.4, 0.2)
    assert pooled["palm_contact"] == pytest.approx(3 / 5)
    assert pooled["palm_gap_mm"]["q50"] == 3.0  # the median of all five gaps
    assert pooled["classes"]["small_wrap"] == pytest.approx(3 / 5)
    text = (tmp_path / "report.md").read_text()
    assert "## Grasp shapes (Table I grasps)" in text
    assert "| multifingan | 2 | 5 | 40% | 40% | 20% |" in text


def _variant_units(full_wins: int, variant_wins: int, units: int, full_eps=0.3, variant_eps=0.1):
    """``units`` EGAD-like and YCB objects, the full model and an untrained variant each;
    the first ``*_wins`` of them held."""
    config = BenchmarkConfig(sets=("egad", "ycb"), variants=(("untrained", "u.pt"),),
                             ablations=(("no_contact", "x.pt"),))
    records = []
    for k in range(units):
        object_set = ("egad", "ycb")[k % 2]
        for source, wins, eps in (("multifingan", full_wins, full_eps + 0.01 * k),
                                  ("multifingan:untrained", variant_wins, variant_eps + 0.01 * k),
                                  ("sa", 0, 0.1)):
            records.append(fake_record(Unit(object_set, f"{object_set}_{k}", "test", 0, source),
                                       config, success=k < wins, eps=eps))
    records.append(fake_record(Unit("egad", "egad_0", "test", 0, "multifingan:no_contact"),
                               config, success=True, eps=0.2))
    return records


def test_the_full_model_against_its_variant_is_paired_by_unit(tmp_path):
    from scipy.stats import binom

    report, _ = write_report(_rows(_variant_units(14, 4, 16)), tmp_path)
    assert set(report["variants"]) == {"multifingan:untrained"}  # the ablation is Table II's
    assert set(report["table_two"]) == {"multifingan:no_contact"}
    cell = report["variants"]["multifingan:untrained"]["all"]
    assert (cell["pairs"], cell["full_successes"], cell["variant_successes"]) == (16, 14, 4)
    # 10 pairs only the full model held, none only the variant: P(X >= 10), X ~ B(10, 1/2).
    assert cell["p_mcnemar_full_greater"] == pytest.approx(binom.sf(9, 10, 0.5))
    per_set = report["variants"]["multifingan:untrained"]
    assert per_set["egad"]["pairs"] + per_set["ycb"]["pairs"] == 16
    assert cell["eps10_paper"]["p_full_greater"] < 0.05
    goal = report["goals"]["physics success above multifingan:untrained (McNemar p < 0.05)"]
    assert goal["met"] and "14/16 vs 4/16" in goal["figure"]
    assert report["goals"]["top-10 epsilon above multifingan:untrained (p < 0.05)"]["met"]
    text = (tmp_path / "report.md").read_text()
    assert "| multifingan:untrained | all | 16 | 14 | 4 |" in text
    # The same successes, but each unit held by one of the two: no evidence either way.
    report = build_report(_rows(_variant_units(8, 8, 16, variant_eps=0.3)))
    goal = report["goals"]["physics success above multifingan:untrained (McNemar p < 0.05)"]
    assert not goal["met"] and goal["p"] is None  # every pair concordant: no test
    goal = report["goals"]["top-10 epsilon above multifingan:untrained (p < 0.05)"]
    assert not goal["met"] and goal["p"] is None  # equal epsilon in every pair


def _data_split(root, split, objects):
    """A grasp-data split of summaries only (the card's inputs), one folder per object."""
    import json

    from cell.taxonomy import GRASP_CLASSES
    from grasp_data.store import OBJECT_FILES, objects_dir
    for name, (above, side, palm, per_class, gaps) in objects.items():
        folder = objects_dir(root, split) / name
        folder.mkdir(parents=True)
        for f in OBJECT_FILES:
            (folder / f).write_bytes(b"")
        (folder / "object.json").write_text(json.dumps({
            "approach_counts": {"above": above, "side": side, "below": 0},
            "palm_gaps_mm": gaps, "palm_contacts": palm,
            "grasps_per_class": dict(zip(GRASP_CLASSES, per_class, strict=True))}))
    return root


def test_the_generated_shapes_are_compared_with_the_training_datas(tmp_path):
    from grasp_data.card import split_shapes
    root = _data_split(tmp_path / "data", "train", {
        "a": (3, 1, 2, [4, 0, 0, 0, 0, 0, 0], [0.0, 1.0, 2.0, 3.0]),
        "b": (1, 5, 4, [0, 0, 0, 0, 0, 0, 6], [4.0, 5.0, 6.0, 7.0, 8.0, 9.0])})
    data = split_shapes(root, "train")
    assert (data["objects"], data["n"]) == (2, 10)
    assert (data["from_above"], data["from_side"], data["palm_contact"]) == (0.4, 0.6, 0.6)
    assert data["classes"]["small_wrap"] == 0.4 and data["classes"]["pinch"] == 0.6
    assert data["palm_gap_mm"]["q50"] == pytest.approx(4.5)
    assert split_shapes(tmp_path / "nothing", "train") is None
    config = BenchmarkConfig(sets=("egad",))
    goal = "generated grasp shares within 10 points of the data's"

    def report_of(shape):
        record = fake_record(Unit("egad", "egad_0", "test", 0, "multifingan"), config)
        record.extra["benchmark"]["quality"]["shape"] = shape
        return write_report(_rows([record]), tmp_path / "out", None, data)[0]

    # 5 grasps: 2 from above (40 %), 3 from the side, 3 on the palm (60 %), 2 small wraps and
    # 3 pinches: the data's shares exactly.
    close = report_of(_shape([2, 3, 0], 3, [2, 0, 0, 0, 0, 0, 3], [1.0, 2.0, 3.0, 4.0, 5.0]))
    assert close["goals"][goal]["met"]
    text = (tmp_path / "out" / "report.md").read_text()
    assert "| training data (train split) | 2 objects | 10 | 40% | 60% | 0% |" in text
    # One pinch more and one small wrap less: 20 points off on each.
    far = report_of(_shape([2, 3, 0], 3, [1, 0, 0, 0, 0, 0, 4], [1.0, 2.0, 3.0, 4.0, 5.0]))
    assert not far["goals"][goal]["met"]
    assert "+20.0 points" in far["goals"][goal]["figure"] or \
        "-20.0 points" in far["goals"][goal]["figure"]
    assert "2 of 11 shares beyond" in far["goals"][goal]["figure"]
    # Without the data the report says so and sets no such goal.
    record = fake_record(Unit("egad", "egad_0", "test", 0, "multifingan"), config)
    record.extra["benchmark"]["quality"]["shape"] = _shape([2, 3, 0], 3, [2, 0, 0, 0, 0, 0, 3],
                                                           [1.0])
    alone, _ = write_report(_rows([record]), tmp_path / "alone")
    assert goal not in alone["goals"]
    assert "not in this report" in (tmp_path / "alone" / "report.md").read_text()
