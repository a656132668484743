"""The physics audit of the grasp data (``grasp_data.audit``, ``apps/audit_grasp_data.py``):
the stratified draw is deterministic, nested and covers every stratum; the audit's source puts
the data's grasp (true frame O) into the oracle's frame; one grasp of a tiny data set made here
is audited end to end, logged under its key, skipped on resume; the report's counts add up."""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from grasp_data.audit_draw import AuditGrasp, stratified_draw
from grasp_data.audit_report import (
    audit_report,
    epsilon_bin,
    failure_category,
    write_report,
)
from grasp_data.audit_source import DataGraspSource, fit_frame

REPO = Path(__file__).resolve().parents[2]


def _grasp(obj: str, i: int, c: int, approach: int, eps: float = 0.05) -> AuditGrasp:
    return AuditGrasp(obj, "egad", obj, i, c, approach, eps, i % 2 == 0, "sampler", 0,
                      np.eye(4), np.eye(4), np.zeros(7), f"{obj}{i}")


def _catalogue() -> list[AuditGrasp]:
    """Strata of 1 to 12 grasps over 1 to 3 objects."""
    out = []
    for c, approach, objects, per in ((0, 0, 1, 1), (0, 1, 2, 3), (4, 0, 3, 4), (6, 0, 3, 2),
                                      (6, 1, 1, 5)):
        for k in range(objects):
            out += [_grasp(f"o{k}", 100 * c + 10 * approach + j, c, approach)
                    for j in range(per)]
    return out


def test_the_stratified_draw_is_deterministic_nested_and_covers_every_stratum():
    catalogue = _catalogue()
    strata = {g.stratum for g in catalogue}
    keys = [g.key for g in stratified_draw(catalogue, 9, np.random.default_rng(4))]
    assert keys == [g.key for g in stratified_draw(catalogue, 9, np.random.default_rng(4))]
    assert keys != [g.key for g in stratified_draw(catalogue, 9, np.random.default_rng(5))]
    first = stratified_draw(catalogue, len(strata), np.random.default_rng(4))
    assert {g.stratum for g in first} == strata  # one of each
    longer = stratified_draw(catalogue, 20, np.random.default_rng(4))
    assert [g.key for g in longer[:9]] == keys  # a larger draw extends a smaller one
    counts = Counter(g.stratum for g in longer)
    full = [s for s in strata if counts[s] < Counter(g.stratum for g in catalogue)[s]]
    assert max(counts[s] for s in full) - min(counts[s] for s in full) <= 1
    # Within a stratum the objects take turns: 3 of (4, 0)'s 12 grasps hit its 3 objects.
    assert {g.object for g in [h for h in longer if h.stratum == (4, 0)][:3]} == \
        {"o0", "o1", "o2"}
    everything = stratified_draw(catalogue, 10_000, np.random.default_rng(0))
    assert sorted(g.key for g in everything) == sorted(g.key for g in catalogue)


def _placed_box(X_WO: np.ndarray):
    """The box's true mesh (O) and the oracle's view of it placed at X_WO (world-aligned
    frame at its centroid, ``trial.perception_stage.oracle_estimate``)."""
    from types import SimpleNamespace

    from objects.primitives import primitive_mesh, primitive_spec

    mesh = primitive_mesh(primitive_spec("box_6x6x12"))
    placed = np.asarray(mesh.vertices) @ X_WO[:3, :3].T + X_WO[:3, 3]
    centre = placed.mean(axis=0)  # any origin will do: the fit finds it
    X_WOhat = np.eye(4)
    X_WOhat[:3, 3] = centre
    return mesh, SimpleNamespace(sdf=SimpleNamespace(mesh=SimpleNamespace(
        vertices=placed - centre))), X_WOhat


def test_the_source_hands_on_the_grasp_in_the_oracles_frame():
    from pydrake.math import RigidTransform, RollPitchYaw

    X_WO = RigidTransform(RollPitchYaw(0.3, -0.2, 2.1), [0.6, 0.05, 0.04]).GetAsMatrix4()
    mesh, obj, X_WOhat = _placed_box(X_WO)
    X_OH = RigidTransform(RollPitchYaw(np.pi, 0.1, 0.4), [0.01, 0.0, 0.13]).GetAsMatrix4()
    q = np.array([0.2, 0.9, 0.9, 0.9, 0.3, 0.3, 0.3])
    hand = object()  # not used by generate
    out = DataGraspSource(X_OH, q, mesh.vertices, 0.1, hand).generate(obj)
    assert out.success and out.X_OH.shape == (1, 4, 4)
    np.testing.assert_allclose(X_WOhat @ out.X_OH[0], X_WO @ X_OH, atol=1e-9)
    np.testing.assert_allclose(out.q_pregrasp[0, :4], [0.2, 0.8, 0.8, 0.8])  # opened by 0.1
    assert out.close_from_pregrasp and out.preshape_openings[0] == 0.0
    # A mesh that is not the true one moved rigidly is a failed stage, not a guessed frame.
    scaled = DataGraspSource(X_OH, q, 1.01 * mesh.vertices, 0.1, hand).generate(obj)
    assert not scaled.success and "not the true mesh" in scaled.status
    other = DataGraspSource(X_OH, q, mesh.vertices[:-1], 0.1, hand).generate(obj)
    assert not other.success and "vertices" in other.status
    X, residual = fit_frame(mesh.vertices, mesh.vertices @ X_WO[:3, :3].T + X_WO[:3, 3])
    np.testing.assert_allclose(X, X_WO, atol=1e-12)
    assert residual < 1e-12


@pytest.mark.parametrize(("stage", "reason", "category"), [
    (None, None, None),
    ("planning", "no_reachable_grasp (1 tried, ...; failed at approach 5)",
     "planning: unreachable"),
    ("judge", "lift: dropped (0 hand links touch it, < 2)", "judge: dropped"),
    ("judge", "rotate_minus: slipped (31.2 deg in the hand > 20 deg)", "judge: slipped"),
    ("judge", "not_judged: the hand did not close on the object", "judge: not judged"),
    ("evaluation", "all 1 candidates reach below the table plane",
     "evaluation: below the table"),
    ("execution", "error: RuntimeError: boom", "error: RuntimeError"),
    ("execution", "close: stopped", "execution"),
])
def test_failure_categories(stage, reason, category):
    assert failure_category(stage, reason) == category


def _rows(n: int) -> list[dict]:
    rows = []
    for k in range(n):
        ok = k % 3 == 0
        stage = None if ok else ("judge" if k % 3 == 1 else "planning")
        reason = None if ok else ("lift: dropped (0 hand links touch it, < 2)"
                                  if stage == "judge" else "no_reachable_grasp (...)")
        c, approach = ("pinch", "precision_sphere", "large_wrap")[k % 3], ("above", "side")[k % 2]
        rows.append({"key": f"o{k % 4}/{k}", "object": f"o{k % 4}", "grasp": k, "trial_id": k,
                     "set": ("ycb", "egad")[k % 2], "family": f"f{k % 5}", "class_name": c,
                     "approach": approach, "stratum": f"{c} / {approach}",
                     "data_epsilon": 0.01 * k,
                     "epsilon_bin": epsilon_bin(0.01 * k, (0.01, 0.03, 0.07)),
                     "palm": ("palm contact", "no palm contact")[k % 2], "settle_turn_deg": k,
                     "settle": ("stayed", "tipped")[k > 5], "success": ok,
                     "failed_stage": stage, "reason": reason,
                     "category": failure_category(stage, reason),
                     "judge_phase": "lift" if stage == "judge" else None,
                     "planning_phase": "approach" if stage == "planning" else None,
                     "wall_s": 30.0 + k})
    return rows


def test_the_reports_counts_add_up(tmp_path):
    rows = _rows(17)
    shares = {r["stratum"]: 1.0 for r in rows}
    shares = {k: 1.0 / len(shares) for k in shares}
    report = audit_report(rows, "val", "key", shares)
    wins = sum(r["success"] for r in rows)
    assert (report["n"], report["successes"]) == (17, wins)
    for field, groups in report["groups"].items():
        assert sum(g["n"] for g in groups) == 17, field
        assert sum(g["successes"] for g in groups) == wins, field
        assert all(g["low"] <= g["rate"] <= g["high"] for g in groups), field
    assert sum(report["failures"].values()) == 17 - wins
    assert sum(report["judge_phases"].values()) == report["failures"]["judge: dropped"]
    assert sum(report["planning_phases"].values()) == report["failures"]["planning: unreachable"]
    assert [g["group"] for g in report["groups"]["epsilon_bin"]] == [
        "eps < 0.01", "eps 0.01-0.03", "eps 0.03-0.07", "eps >= 0.07"]  # in their order
    weighted = report["weighted_by_data"]
    assert weighted["data_share_covered"] == pytest.approx(1.0)
    per_stratum = {}
    for r in rows:
        per_stratum.setdefault(r["stratum"], []).append(r["success"])
    assert weighted["rate"] == pytest.approx(np.mean([np.mean(v) for v in per_stratum.values()]))
    assert weighted["low"] <= weighted["rate"] <= weighted["high"]
    paths = write_report(report, rows, tmp_path)
    assert sorted(p.name for p in paths) == ["outcomes.json", "report.json", "report.md",
                                             "report.png"]
    outcomes = json.loads((tmp_path / "outcomes.json").read_text())["grasps"]
    assert [(o["object"], o["grasp"], o["success"]) for o in outcomes] == \
        [(r["object"], r["grasp"], r["success"]) for r in rows]
    text = (tmp_path / "report.md").read_text()
    assert f"{wins}/17" in text and "## By taxonomy class" in text and "judge: dropped" in text


# ---- end to end on a tiny data set of one primitive -------------------------------------------

def _app(name: str, args: list[str]) -> int:
    sys.path.insert(0, str(REPO / "apps"))
    module = __import__(name)
    return module.main(args)


@pytest.fixture(scope="module")
def audited(tmp_path_factory):
    """A data set of box_5x5x5 (1 view, 3 grasps) and one grasp of it audited."""
    root = tmp_path_factory.mktemp("audit")
    data = root / "grasps"
    assert _app("make_grasp_data", ["--split", "train", "--sets", "primitives", "--objects",
                                    "box_5x5x5", "--views", "1", "--grasps", "3", "--sa-runs",
                                    "0", "--workers", "1", "--seed", "5", "--out",
                                    str(data)]) == 0
    args = ["--split", "train", "--data", str(data), "--grasps", "1", "--log",
            str(root / "audit.sqlite"), "--out", str(root / "report")]
    code = _app("audit_grasp_data", args)
    return root, data, args, code


def _trials(root: Path):
    from trial.log import TrialLog

    with TrialLog(root / "audit.sqlite") as log:
        return log.trials()


def test_one_grasp_is_audited_end_to_end_and_logged_under_its_key(audited):
    from grasp_data.audit_draw import load_catalogue

    root, data, _, code = audited
    assert code == 0
    (row,) = _trials(root)
    audit = row.extra["audit"]
    (drawn,) = stratified_draw(load_catalogue(data, "train"), 1, np.random.default_rng(0))
    assert audit["key"] == drawn.key == f"box_5x5x5/{row.series_k}"
    assert row.grasp_source == "grasp_data" and row.oracle_perception and row.num_candidates == 1
    assert row.failed_stage not in ("aborted", "grasp_source") and \
        not (row.reason or "").startswith("error"), row.reason
    # The candidate's hand is the data's grasp on the object where it lies: the box does not
    # turn settling (it sinks about 9 mm into the table within its 0.5 s: the twin's point
    # contact with the table), so it is also where the data placed it.
    assert audit["settle_turn_deg"] < 1.0 and audit["settle_shift_m"] < 0.015
    X_WH = np.asarray(audit["X_WH"])
    np.testing.assert_allclose(X_WH, np.asarray(audit["X_WO_settled"]) @ drawn.X_OH, atol=1e-6)
    expected = drawn.X_WO @ drawn.X_OH
    assert np.linalg.norm(X_WH[:3, 3] - expected[:3, 3]) < 0.015
    cos = (np.trace(X_WH[:3, :3].T @ expected[:3, :3]) - 1.0) / 2.0
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))) < 2.0


def test_resume_skips_the_audited_grasp_and_the_report_counts_it(audited, monkeypatch, capsys):
    from station.twin.runner import StationSimulation

    root, _, args, _ = audited
    assert _app("audit_grasp_data", args) == 2  # the log holds it: --resume or a new log
    assert "--resume" in capsys.readouterr().err

    def refuse(self, *a, **k):
        raise AssertionError("a twin was built for a grasp the log holds")

    monkeypatch.setattr(StationSimulation, "__init__", refuse)
    assert _app("audit_grasp_data", [*args, "--resume"]) == 0
    assert "1 already in" in capsys.readouterr().out
    assert len(_trials(root)) == 1
    assert _app("audit_grasp_data", [*args, "--report-only"]) == 0
    report = json.loads((root / "report" / "report.json").read_text())
    (row,) = _trials(root)
    assert report["n"] == 1 and report["successes"] == int(row.success)
    assert all(sum(g["n"] for g in groups) == 1 for groups in report["groups"].values())
    assert sum(report["failures"].values()) == 1 - int(row.success)
    outcomes = json.loads((root / "report" / "outcomes.json").read_text())["grasps"]
    assert outcomes == [{"object": "box_5x5x5", "grasp": row.series_k, "success": row.success,
                         "failed_stage": row.failed_stage, "reason": row.reason,
                         "category": failure_category(row.failed_stage, row.reason),
                         "trial_id": row.id}]
