"""The physics audit's report (``grasp_data.audit``), from the trial log alone.

Rows are the audit's logged trials of one series (the last trial of each grasp key; aborted
trials are no verdict and are left out). The report gives the success rate with Wilson 95 %
intervals overall, per taxonomy class, approach (from above / the side / below), object set and
family, analytic quality (the data's epsilon in bins, palm contact yes / no) and stratum; the
failures by reason (:func:`failure_category`: planning unreachable, judge dropped or slipped,
...), the judge's failing phases and the planner's failing phases; and the seconds one audited
grasp took. With the split's stratum shares (``shares``) it also gives the success rate weighted
as the data are (the draw gives every stratum the same number of grasps, so the plain rate
over-represents rare strata).

:func:`write_report` writes ``report.md``, ``report.json``, ``report.png``
(``grasp_data.audit_plot``) and ``outcomes.json``: per grasp its object, index, success and
reason, for a training run that weights or filters the data by physics success.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trial.log import TrialLog
from trial.stats import success_table, wilson_interval
from trial.stop import ABORTED_STAGE

__all__ = ["GROUPS", "ReportConfig", "audit_report", "audit_rows", "failure_category",
           "stratum_shares", "write_report"]

GROUPS = (("class_name", "taxonomy class"), ("approach", "approach"),
          ("set", "object set"), ("family", "object family"),
          ("epsilon_bin", "data's epsilon"), ("palm", "palm contact"),
          ("settle", "how the object settled"), ("stratum", "stratum (class / approach)"))
"""(row field, title) of each grouping of the report."""


@dataclass(frozen=True)
class ReportConfig:
    epsilon_edges: tuple[float, ...] = (0.01, 0.03, 0.07)
    """[-] bin edges of the data's epsilon (about its quartiles on val)."""
    confidence: float = 0.95
    tip_deg: float = 5.0
    """[deg] an object that turned this much or more while it settled (from the data's
    resting pose to where the trial found it) tipped."""


def settle_group(turn_deg: float | None, tip_deg: float) -> str:
    if turn_deg is None:
        return "unknown"
    return f"tipped (>= {tip_deg:g} deg)" if turn_deg >= tip_deg else \
        f"stayed (< {tip_deg:g} deg)"


def epsilon_bin(epsilon: float, edges: tuple[float, ...]) -> str:
    k = int(np.searchsorted(edges, epsilon, side="right"))
    if k == 0:
        return f"eps < {edges[0]:g}"
    if k == len(edges):
        return f"eps >= {edges[-1]:g}"
    return f"eps {edges[k - 1]:g}-{edges[k]:g}"


def failure_category(failed_stage: str | None, reason: str | None) -> str | None:
    """What ended a failed trial, coarsely: ``planning: unreachable``, ``judge: dropped``,
    ``judge: slipped``, ``judge: not judged``, ``evaluation: below the table``, ``execution``,
    ``grasp_source``, ``error: <type>``; None for a success."""
    if failed_stage is None:
        return None
    reason = reason or ""
    if reason.startswith("error:"):
        return "error: " + reason.split(":")[1].strip()
    if failed_stage == "planning":
        return "planning: unreachable"
    if failed_stage == "judge":
        verdict = reason.split(": ", 1)[-1]
        for word in ("dropped", "slipped"):
            if verdict.startswith(word):
                return f"judge: {word}"
        return "judge: not judged"
    if failed_stage == "evaluation":
        return "evaluation: below the table"
    return failed_stage


def _planning_phase(extra: dict) -> str | None:
    attempts = (extra.get("plan") or {}).get("attempts") or []
    return attempts[-1]["phase"] if attempts else None


def audit_rows(log: TrialLog, key: str, config: ReportConfig = ReportConfig()) -> list[dict]:
    """The audit's rows of series ``key``, one per grasp (its last trial with a verdict)."""
    from planner.grasp_stats import APPROACH_KINDS

    last: dict[str, object] = {}
    for row in log.trials(series_key=key):
        if row.failed_stage != ABORTED_STAGE and "audit" in row.extra:
            last[row.extra["audit"]["key"]] = row
    out = []
    for row in sorted(last.values(), key=lambda r: (r.object_name, r.series_k)):
        a = row.extra["audit"]
        approach = APPROACH_KINDS[a["approach"]]
        out.append({
            "key": a["key"], "object": a["object"], "grasp": a["grasp"], "trial_id": row.id,
            "set": a["set"], "family": a["family"], "class_name": a["class_name"],
            "approach": approach, "stratum": f"{a['class_name']} / {approach}",
            "data_epsilon": a["data_epsilon"],
            "epsilon_bin": epsilon_bin(a["data_epsilon"], config.epsilon_edges),
            "palm": "palm contact" if a["palm_contact"] else "no palm contact",
            "settle_turn_deg": a.get("settle_turn_deg"),
            "settle": settle_group(a.get("settle_turn_deg"), config.tip_deg),
            "success": bool(row.success), "failed_stage": row.failed_stage,
            "reason": row.reason, "category": failure_category(row.failed_stage, row.reason),
            "judge_phase": row.reason.split(":")[0] if row.failed_stage == "judge" else None,
            "planning_phase": _planning_phase(row.extra) if row.failed_stage == "planning"
            else None, "wall_s": a.get("wall_s")})
    return out


def _order(config: ReportConfig) -> dict[str, list[str]]:
    """The groups of a field that have an order of their own, in it (others: sorted)."""
    from cell.taxonomy import GRASP_CLASSES
    from planner.grasp_stats import APPROACH_KINDS

    edges = config.epsilon_edges
    bins = [epsilon_bin(e, edges) for e in (-1.0, *edges)]
    return {"class_name": list(GRASP_CLASSES), "approach": list(APPROACH_KINDS),
            "epsilon_bin": bins}


def _groups(rows: list[dict], field: str, config: ReportConfig) -> list[dict]:
    table = success_table(rows, by=(field,), confidence=config.confidence, totals=False)
    order = _order(config).get(field)
    if order is not None:
        table.sort(key=lambda r: order.index(r.group[field]) if r.group[field] in order
                   else len(order))
    return [{"group": r.group[field], "n": r.n, "successes": r.successes, "rate": r.rate,
             "low": r.low, "high": r.high} for r in table]


def stratum_shares(catalogue) -> dict[str, float]:
    """{``class / approach``: share of the split's grasps} of a catalogue
    (``grasp_data.audit_draw.load_catalogue``)."""
    from planner.grasp_stats import APPROACH_KINDS

    counts = Counter(f"{g.class_name} / {APPROACH_KINDS[g.approach]}" for g in catalogue)
    total = sum(counts.values())
    return {k: v / total for k, v in sorted(counts.items())} if total else {}


def _weighted(rows: list[dict], shares: dict[str, float], confidence: float) -> dict:
    """The success rate weighted by the split's stratum shares over the strata audited, its
    Wilson interval at the effective sample size (Kish: 1 / sum w^2 / n, rounded), and the
    share of the split's grasps those strata hold."""
    by = Counter(r["stratum"] for r in rows)
    wins = Counter(r["stratum"] for r in rows if r["success"])
    covered = sum(shares.get(s, 0.0) for s in by)
    if covered <= 0.0:
        return {"rate": None, "low": None, "high": None, "n_effective": 0,
                "data_share_covered": 0.0}
    weights = {s: shares.get(s, 0.0) / covered for s in by}
    rate = sum(w * wins[s] / by[s] for s, w in weights.items())
    n_eff = max(1, round(1.0 / sum(w * w / by[s] for s, w in weights.items())))
    low, high = wilson_interval(min(n_eff, round(rate * n_eff)), n_eff, confidence)
    return {"rate": rate, "low": min(low, rate), "high": max(high, rate), "n_effective": n_eff,
            "data_share_covered": covered}


def audit_report(rows: list[dict], split: str, key: str,
                 shares: dict[str, float] | None = None,
                 config: ReportConfig = ReportConfig()) -> dict:
    """The report's numbers (module docstring) of ``rows`` (:func:`audit_rows`)."""
    n, wins = len(rows), sum(r["success"] for r in rows)
    low, high = wilson_interval(wins, n, config.confidence)
    failed = [r for r in rows if not r["success"]]
    walls = [r["wall_s"] for r in rows if r["wall_s"] is not None]
    moved = [r["wall_s"] for r in rows if r["wall_s"] is not None
             and r["failed_stage"] in (None, "execution", "judge")]
    return {
        "split": split, "series_key": key, "n": n, "successes": wins,
        "rate": wins / n if n else None, "low": low, "high": high,
        "weighted_by_data": None if shares is None else _weighted(rows, shares,
                                                                  config.confidence),
        "groups": {field: _groups(rows, field, config) for field, _ in GROUPS},
        "failures": dict(Counter(r["category"] for r in failed).most_common()),
        "judge_phases": dict(Counter(r["judge_phase"] for r in failed
                                     if r["judge_phase"]).most_common()),
        "planning_phases": dict(Counter(r["planning_phase"] for r in failed
                                        if r["planning_phase"]).most_common()),
        "seconds_per_grasp": {"median": float(np.median(walls)) if walls else None,
                              "mean": float(np.mean(walls)) if walls else None,
                              "total": float(np.sum(walls)) if walls else 0.0,
                              "executed_median": float(np.median(moved)) if moved else None,
                              "executed": len(moved)},
        "epsilon_edges": list(config.epsilon_edges)}


def _rate(g: dict) -> str:
    return f"{g['successes']}/{g['n']} | {g['rate']:.0%} | [{g['low']:.0%}, {g['high']:.0%}]"


def report_markdown(report: dict) -> str:
    lines = [f"# Physics audit of the grasp data: {report['split']}", "",
             "One trial per grasp in the twin: the object at its view's resting pose, oracle "
             "perception, the grasp as the only candidate (its closed posture opened by the "
             "pre-grasp gap), planned, executed and judged as the trial does.", ""]
    if not report["n"]:
        return "\n".join([*lines, "No audited grasp in the log yet.", ""])
    lines.append(f"- success: {report['successes']}/{report['n']} = {report['rate']:.1%} "
                 f"(Wilson 95 % [{report['low']:.1%}, {report['high']:.1%}])")
    w = report["weighted_by_data"]
    if w and w["rate"] is not None:
        lines.append(f"- weighted by the data's stratum shares: {w['rate']:.1%} (Wilson 95 % "
                     f"[{w['low']:.1%}, {w['high']:.1%}] at the effective sample size "
                     f"{w['n_effective']}; the audited strata hold "
                     f"{w['data_share_covered']:.1%} of the split's grasps)")
    s = report["seconds_per_grasp"]
    executed = (f"; the {s['executed']} that reached execution: median "
                f"{s['executed_median']:.0f}" if s["executed"] else "")
    lines += [f"- seconds per audited grasp: median {s['median']:.0f}, mean {s['mean']:.0f}"
              f"{executed}; {s['total'] / 60:.1f} min in all",
              f"- series key: `{report['series_key']}`", ""]
    for field, title in GROUPS:
        lines += [f"## By {title}", "", f"| {title} | success | rate | Wilson 95 % |",
                  "|---|---|---|---|"]
        lines += [f"| {g['group']} | {_rate(g)} |" for g in report["groups"][field]]
        lines.append("")
    for name, title in (("failures", "Failures by reason"),
                        ("judge_phases", "Judge failures by phase"),
                        ("planning_phases", "Planning failures by the last phase tried")):
        lines += [f"## {title}", "", "| reason | grasps |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in report[name].items()] or ["| none | 0 |"]
        lines.append("")
    return "\n".join(lines)


def write_report(report: dict, rows: list[dict], out: str | Path) -> list[Path]:
    """``report.md``, ``report.json``, ``report.png`` and ``outcomes.json`` in ``out``."""
    from grasp_data.audit_plot import write_audit_plot

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "report.md", out / "report.json", out / "outcomes.json"]
    paths[0].write_text(report_markdown(report))
    paths[1].write_text(json.dumps(report, indent=1) + "\n")
    outcomes = [{k: r[k] for k in ("object", "grasp", "success", "failed_stage", "reason",
                                   "category", "trial_id")} for r in rows]
    paths[2].write_text(json.dumps({"split": report["split"],
                                    "series_key": report["series_key"],
                                    "grasps": outcomes}, indent=1) + "\n")
    paths.append(write_audit_plot(report, out / "report.png"))
    return paths
