"""The benchmark's report, from the trial log's unit rows: ``report.json``, ``report.md`` and
PNGs.

- **Table I** (per set and source): the mean +- std over units of the top-10 epsilon and
  interpenetration, the force-closure share, the median sampling and evaluation times. Each
  learned source is paired with ``sa`` unit by unit (same object, same pose, same views):
  one-sided Wilcoxon signed-rank p for epsilon greater and for interpenetration smaller, and
  the median over the pairs of SA's sampling time over the source's.
- **Table II** (EGAD): each ablation checkpoint (``multifingan:<name>``) against the full model,
  when the run has any.
- **Table III analogue**: each source's physics success rate with its Wilson 95 % interval,
  overall and per set; a one-sided Fisher exact test against ``sa``; the median shape-completion,
  sampling, evaluation and planning times of its trials.
- Fig. 5-style histograms, the per-object success grid, the failure stages.
- The executed grasps (``executed``): from above or from the side, hand links at the grip,
  grips touching nothing, force closure, each with its successes (why the trials failed).
- The project's goals, each met or not, with the figure behind it.

Units whose physics trial did not run (``not_run``) or was aborted are left out of the success
rates; units whose sampling found no usable view are left out of Table I and counted.
"""

from __future__ import annotations

import json
import logging
from collections import Counter
from pathlib import Path

import numpy as np

from experiment.unit import NOT_RUN
from trial.stats import wilson_interval
from trial.stop import ABORTED_STAGE

__all__ = ["EXCLUDED_STAGES", "GOALS", "build_report", "write_report"]

_log = logging.getLogger(__name__)

BASELINE = "sa"
LEARNED = "multifingan"
EXCLUDED_STAGES = (NOT_RUN, ABORTED_STAGE)
"""``failed_stage`` of units without a verdict: left out of the success rates."""

GOALS = {"speed_ratio": 30.0, "success_rate": 0.80, "success_margin": 0.15, "alpha": 0.05}
"""The project's goals: Multi-FinGAN's epsilon above SA's and its interpenetration no worse
(one-sided p < alpha), sampling >= 30x faster, physics success >= 80 % and >= 15 points above
SA."""


def _source(row) -> str:
    return row.extra["benchmark"]["unit"]["source"]


def _pose(row) -> int:
    return int(row.extra["benchmark"]["unit"]["pose"])


def _quality(row) -> dict:
    return row.extra["benchmark"]["quality"]


def _mean_std(values) -> list[float] | None:
    values = np.asarray(values, dtype=float)
    return [float(values.mean()), float(values.std())] if len(values) else None


def _median(values) -> float | None:
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None


def _wilcoxon(x, y, alternative: str) -> float | None:
    from scipy.stats import wilcoxon

    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 2 or np.allclose(x, y):
        return None
    return float(wilcoxon(x, y, alternative=alternative).pvalue)


def _pairs(rows, source: str, baseline: str, object_set: str | None):
    """{(object, pose): (source's quality, baseline's quality)} where both are ok."""
    by_unit = {}
    for row in rows:
        if object_set is not None and row.object_set != object_set:
            continue
        if _quality(row).get("status") == "ok":
            by_unit[(row.object_name, _pose(row), _source(row))] = _quality(row)
    return {(n, p): (q, by_unit[(n, p, baseline)]) for (n, p, s), q in by_unit.items()
            if s == source and (n, p, baseline) in by_unit}


def _table_one(rows, sources, sets) -> dict:
    table = {}
    for object_set in sets:
        cell = {}
        for source in sources:
            units = [r for r in rows if r.object_set == object_set and _source(r) == source]
            ok = [_quality(r) for r in units if _quality(r).get("status") == "ok"]
            if not units:
                continue
            cell[source] = {
                "units": len(units), "units_ok": len(ok),
                "eps10": _mean_std([q["eps10"] for q in ok]),
                "int10_cm3": _mean_std([q["int10_cm3"] for q in ok]),
                "int10_cm3_median": _median([q["int10_cm3"] for q in ok]),
                "fc_share": _mean_std([q["fc_share"] for q in ok]),
                "sample_s_median": _median([q["sample_s"] for q in ok]),
                "evaluate_s_median": _median([q["evaluate_s"] for q in ok])}
            if source != BASELINE:
                pairs = list(_pairs(rows, source, BASELINE, object_set).values())
                if pairs:
                    cell[source]["vs_sa"] = {
                        "pairs": len(pairs),
                        "p_eps_greater": _wilcoxon([a["eps10"] for a, _ in pairs],
                                                   [b["eps10"] for _, b in pairs], "greater"),
                        "p_int_less": _wilcoxon([a["int10_cm3"] for a, _ in pairs],
                                                [b["int10_cm3"] for _, b in pairs], "less"),
                        "speed_ratio_median": _median([b["sample_s"] / a["sample_s"]
                                                       for a, b in pairs if a["sample_s"]])}
        if cell:
            table[object_set] = cell
    return table


def _table_two(rows) -> dict:
    """Ablations on EGAD against the full model, paired by unit."""
    egad = [r for r in rows if r.object_set == "egad"]
    variants = sorted({_source(r) for r in egad if _source(r).startswith(LEARNED + ":")})
    out = {}
    for variant in variants:
        pairs = list(_pairs(egad, variant, LEARNED, "egad").values())
        out[variant] = {
            "pairs": len(pairs),
            "eps10": _mean_std([a["eps10"] for a, _ in pairs]),
            "int10_cm3": _mean_std([a["int10_cm3"] for a, _ in pairs]),
            "full_eps10": _mean_std([b["eps10"] for _, b in pairs]),
            "full_int10_cm3": _mean_std([b["int10_cm3"] for _, b in pairs]),
            "p_full_eps_greater": _wilcoxon([b["eps10"] for _, b in pairs],
                                            [a["eps10"] for a, _ in pairs], "greater")}
    return out


def _judged(rows) -> list:
    return [r for r in rows if r.failed_stage not in EXCLUDED_STAGES]


def _rate(rows) -> dict:
    n, s = len(rows), sum(bool(r.success) for r in rows)
    low, high = wilson_interval(s, n) if n else (None, None)
    return {"trials": n, "successes": s, "rate": s / n if n else None,
            "wilson95": [low, high]}


def _table_three(rows, sources, sets) -> dict:
    from scipy.stats import fisher_exact

    judged = _judged(rows)
    out = {}
    for source in sources:
        mine = [r for r in judged if _source(r) == source]
        if not mine and not [r for r in rows if _source(r) == source]:
            continue
        entry = {"overall": _rate(mine),
                 "per_set": {s: _rate([r for r in mine if r.object_set == s]) for s in sets},
                 "median_s": {stage: _median([r.stage_times.get(stage) for r in mine])
                              for stage in ("completion", "grasp_source", "evaluation",
                                            "planning")}}
        base = [r for r in judged if _source(r) == BASELINE]
        if source != BASELINE and mine and base:
            a, b = entry["overall"]["successes"], len(mine) - entry["overall"]["successes"]
            c = sum(bool(r.success) for r in base)
            d = len(base) - c
            entry["fisher_p_greater_than_sa"] = float(
                fisher_exact([[a, b], [c, d]], alternative="greater").pvalue)
        out[source] = entry
    return out


def _failure(row) -> str:
    if row.success:
        return "success"
    if row.failed_stage == "judge" and row.reason and ":" in row.reason:
        return f"judge: {row.reason.split(':')[0]}"
    return row.failed_stage or "unknown"


TOP_DOWN_COS = 0.7071
"""An executed grasp approaches from above when its approach axis is within 45 deg of straight
down (world)."""


def _grip(row) -> dict | None:
    """What the judge saw at the grip (``close``) of a trial that executed a grasp."""
    return (((row.extra or {}).get("judge") or {}).get("phases") or {}).get("close")


def _from_above(row) -> bool | None:
    grasp = row.chosen_grasp or {}
    if "X_OH" not in grasp or "X_WO_estimate" not in grasp:
        return None
    X_WH = np.asarray(grasp["X_WO_estimate"], dtype=float) @ np.asarray(grasp["X_OH"], float)
    return bool(-X_WH[2, 2] > TOP_DOWN_COS)


def _executed(rows, sources) -> dict:
    """Per source, the executed grasps as the physics saw them: approach from above or from the
    side (each with its success), hand links touching at the grip, grips touching nothing
    (the object missed or pushed away by the approach or the closing fingers), force closure
    (on the estimated mesh) and its success."""
    out = {}
    for source in sources:
        mine = [(r, grip, _from_above(r)) for r in _judged(rows) if _source(r) == source
                for grip in [_grip(r)] if grip is not None]
        if not mine:
            continue
        links = [(r, grip.get("hand_links")) for r, grip, _ in mine]
        nothing = [r for r, n in links if n == 0]
        out[source] = {
            "executed": len(mine),
            "from_above": _rate([r for r, _, above in mine if above]),
            "from_side": _rate([r for r, _, above in mine if above is False]),
            "grip_links_median": _median([n for _, n in links if n is not None]),
            "grip_touching_nothing": len(nothing),
            "grip_touching_nothing_successes": sum(bool(r.success) for r in nothing),
            "force_closure": _rate([r for r, _, _ in mine if r.force_closure])}
    return out


def _goals(table_one, table_three) -> dict:
    goals = {}
    alpha = GOALS["alpha"]
    for object_set, cell in table_one.items():
        vs = cell.get(LEARNED, {}).get("vs_sa")
        if vs is None:
            continue
        p_eps, p_int = vs["p_eps_greater"], vs["p_int_less"]
        mf, sa = cell[LEARNED], cell[BASELINE]
        goals[f"{object_set}: epsilon above SA (p < {alpha})"] = {
            "met": p_eps is not None and p_eps < alpha,
            "figure": f"mean {_fmt(mf['eps10'])} vs {_fmt(sa['eps10'])}, p = {_p(p_eps)} "
                      f"({vs['pairs']} pairs)"}
        no_worse = (p_int is not None and p_int < alpha) or (
            mf["int10_cm3"] is not None and mf["int10_cm3"][0] <= sa["int10_cm3"][0])
        goals[f"{object_set}: interpenetration no worse than SA"] = {
            "met": bool(no_worse),
            "figure": f"mean {mf['int10_cm3'][0]:.2f} vs {sa['int10_cm3'][0]:.2f} cm^3, "
                      f"p(less) = {_p(p_int)}"}
        ratio = vs["speed_ratio_median"]
        goals[f"{object_set}: sampling >= {GOALS['speed_ratio']:.0f}x faster than SA"] = {
            "met": ratio is not None and ratio >= GOALS["speed_ratio"],
            "figure": "n/a" if ratio is None else f"median ratio {ratio:.0f}x"}
    mf, sa = table_three.get(LEARNED), table_three.get(BASELINE)
    if mf and mf["overall"]["trials"]:
        rate = mf["overall"]["rate"]
        goals[f"physics success >= {GOALS['success_rate']:.0%}"] = {
            "met": rate >= GOALS["success_rate"],
            "figure": f"{mf['overall']['successes']}/{mf['overall']['trials']} = {rate:.0%}"}
        if sa and sa["overall"]["trials"]:
            margin = rate - sa["overall"]["rate"]
            goals[f"physics success >= {GOALS['success_margin'] * 100:.0f} points above SA"] = {
                "met": margin >= GOALS["success_margin"],
                "figure": f"{margin * 100:+.0f} points (SA {sa['overall']['rate']:.0%}); "
                          f"Fisher p = {_p(mf.get('fisher_p_greater_than_sa'))}"}
    return goals


def build_report(rows, config=None) -> dict:
    """The report as a dict (module docstring) of the unit rows ``rows``."""
    rows = [r for r in rows if (r.extra or {}).get("benchmark")]
    sources = sorted({_source(r) for r in rows}, key=lambda s: (s != LEARNED, s != BASELINE, s))
    sets = sorted({r.object_set for r in rows})
    table_one = _table_one(rows, sources, sets)
    table_three = _table_three(rows, sources, sets)
    objects = sorted({(r.object_set, r.object_name) for r in rows})
    grid = {f"{s}/{n}": {f"{_source(r)}/pose{_pose(r)}": (
        "success" if r.success else (r.failed_stage or "failed"))
        for r in rows if (r.object_set, r.object_name) == (s, n)} for s, n in objects}
    return {
        "config": None if config is None else {k: v for k, v in vars(config).items()},
        "units": len(rows), "sources": sources, "sets": sets,
        "views": sorted({_quality(r).get("views") for r in rows} - {None}),
        "no_usable_view": dict(Counter(_source(r) for r in rows
                                       if _quality(r).get("status") != "ok")),
        "table_one": table_one, "table_two": _table_two(rows), "table_three": table_three,
        "failures": {s: dict(Counter(_failure(r) for r in _judged(rows)
                                     if _source(r) == s).most_common()) for s in sources},
        "executed": _executed(rows, sources),
        "success_grid": grid, "goals": _goals(table_one, table_three)}


def _fmt(pair, digits=3) -> str:
    return "—" if pair is None else f"{pair[0]:.{digits}f} ± {pair[1]:.{digits}f}"


def _p(value) -> str:
    return "n/a" if value is None else f"{value:.3g}"


def _seconds(value) -> str:
    return "—" if value is None else f"{value:.2f}"


def _markdown(report: dict, pngs: list[Path]) -> str:
    lines = ["# Benchmark report", "",
             f"{report['units']} units; sources {', '.join(report['sources'])}; sets "
             f"{', '.join(report['sets'])}.", ""]
    lines += ["## Table I: grasp quality and sampling time", "",
              f"Per unit: {', '.join(map(str, report['views'])) or '—'} rendered views; the "
              "mean of the 10 best grasps by ε, evaluated with close-hand on the true mesh; "
              "p: one-sided Wilcoxon signed-rank over the units paired with SA.", "",
              "| set | source | units (ok) | top-10 ε | top-10 interp. [cm³] | FC share | "
              "sampling [s] | evaluation [s] | p(ε > SA) | p(interp. < SA) | SA time / time |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for object_set, cell in report["table_one"].items():
        for source, t in cell.items():
            vs = t.get("vs_sa", {})
            ratio = vs.get("speed_ratio_median")
            lines.append(
                f"| {object_set} | {source} | {t['units']} ({t['units_ok']}) | {_fmt(t['eps10'])} "
                f"| {_fmt(t['int10_cm3'], 2)} (median {_seconds(t['int10_cm3_median'])}) | "
                f"{_fmt(t['fc_share'], 2)} | {_seconds(t['sample_s_median'])} | "
                f"{_seconds(t['evaluate_s_median'])} | {_p(vs.get('p_eps_greater'))} | "
                f"{_p(vs.get('p_int_less'))} | {'—' if ratio is None else f'{ratio:.0f}×'} |")
    lines += ["", "## Table II: ablations on EGAD", ""]
    if report["table_two"]:
        lines += ["| variant | pairs | ε | interp. [cm³] | full model ε | p(full > variant) |",
                  "|---|---|---|---|---|---|"]
        for variant, t in report["table_two"].items():
            lines.append(f"| {variant} | {t['pairs']} | {_fmt(t['eps10'])} | "
                         f"{_fmt(t['int10_cm3'], 2)} | {_fmt(t['full_eps10'])} | "
                         f"{_p(t['p_full_eps_greater'])} |")
    else:
        lines.append("No ablation checkpoints in this run (`--ablation NAME=CHECKPOINT`).")
    lines += ["", "## Table III analogue: physics success in the twin", "",
              "| source | success | rate [Wilson 95 %] | per set | Fisher p (> SA) | "
              "completion [s] | sampling [s] | evaluation [s] | planning [s] |",
              "|---|---|---|---|---|---|---|---|---|"]
    for source, t in report["table_three"].items():
        o = t["overall"]
        rate = "—" if o["rate"] is None else \
            f"{o['rate']:.0%} [{o['wilson95'][0]:.0%}, {o['wilson95'][1]:.0%}]"
        per_set = ", ".join(f"{s} {r['successes']}/{r['trials']}"
                            for s, r in t["per_set"].items())
        m = t["median_s"]
        lines.append(f"| {source} | {o['successes']}/{o['trials']} | {rate} | {per_set} | "
                     f"{_p(t.get('fisher_p_greater_than_sa'))} | {_seconds(m['completion'])} | "
                     f"{_seconds(m['grasp_source'])} | {_seconds(m['evaluation'])} | "
                     f"{_seconds(m['planning'])} |")
    lines += ["", "## Goals", "", "| goal | met | figure |", "|---|---|---|"]
    for goal, g in report["goals"].items():
        lines.append(f"| {goal} | {'yes' if g['met'] else '**no**'} | {g['figure']} |")
    lines += ["", "## Failure stages", ""]
    for source, counts in report["failures"].items():
        lines.append(f"- {source}: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    if report["no_usable_view"]:
        lines.append("- units without a usable view (left out of Table I): " + ", ".join(
            f"{k} {v}" for k, v in report["no_usable_view"].items()))
    if report.get("executed"):
        lines += ["", "## Executed grasps", "",
                  "From above: the approach axis within 45° of straight down. Links: hand links "
                  "touching the object at the grip (the judge's `close`); none touching means "
                  "the fingers missed it or the approach or the closing pushed it away. Force "
                  "closure: after close-hand on the estimated mesh.", "",
                  "| source | executed | from above (success) | from the side (success) | "
                  "median links at grip | grips touching nothing | force closure (success) |",
                  "|---|---|---|---|---|---|---|"]

        def cell(r):
            return f"{r['trials']} ({r['successes']})"
        for source, e in report["executed"].items():
            lines.append(
                f"| {source} | {e['executed']} | {cell(e['from_above'])} | "
                f"{cell(e['from_side'])} | {_seconds(e['grip_links_median'])} | "
                f"{e['grip_touching_nothing']} | {cell(e['force_closure'])} |")
    lines += ["", "## Success per object", ""]
    columns = sorted({c for cells in report["success_grid"].values() for c in cells})
    lines += ["| object | " + " | ".join(columns) + " |",
              "|---|" + "---|" * len(columns)]
    for name, cells in report["success_grid"].items():
        lines.append(f"| {name} | " + " | ".join(
            {"success": "✓"}.get(cells.get(c), cells.get(c, "")) for c in columns) + " |")
    if pngs:
        lines += ["", "## Figures", ""] + [f"- `{p.name}`" for p in pngs]
    return "\n".join(lines) + "\n"


def _plots(rows, report: dict, folder: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    sources = report["sources"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    for ax, (key, label) in zip(axes, (("eps10", "top-10 epsilon"),
                                       ("int10_cm3", "top-10 interpenetration [cm^3]")),
                                strict=True):
        values = [[_quality(r)[key] for r in rows
                   if _source(r) == s and _quality(r).get("status") == "ok"] for s in sources]
        if any(values):
            ax.hist(values, bins=12, label=sources)
            ax.legend()
        ax.set_xlabel(label)
        ax.set_ylabel("units")
    fig.tight_layout()
    written.append(folder / "fig5_histograms.png")
    fig.savefig(written[-1], dpi=90)
    plt.close(fig)

    grid = report["success_grid"]
    columns = sorted({c for cells in grid.values() for c in cells})
    if grid and columns:
        codes = {"success": 2, None: 0}
        data = np.array([[codes.get(cells.get(c), 1) for c in columns]
                         for cells in grid.values()], dtype=float)
        fig, ax = plt.subplots(figsize=(1.2 + 0.9 * len(columns), 1.0 + 0.25 * len(grid)))
        from matplotlib.colors import ListedColormap
        ax.imshow(data, cmap=ListedColormap(["#dddddd", "#d9534f", "#5cb85c"]), vmin=0, vmax=2,
                  aspect="auto")
        ax.set_xticks(range(len(columns)), columns, rotation=45, ha="right", fontsize=7)
        ax.set_yticks(range(len(grid)), list(grid), fontsize=7)
        ax.set_title("success (green), failure (red), not run (grey)", fontsize=8)
        fig.tight_layout()
        written.append(folder / "success_grid.png")
        fig.savefig(written[-1], dpi=90)
        plt.close(fig)
    return written


def write_report(rows, folder: Path, config=None) -> tuple[dict, list[Path]]:
    """Write ``report.json``, ``report.md`` and the PNGs into ``folder``; the report and the
    files written."""
    from trial.report_plots import write_report_plots

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = [r for r in rows if (r.extra or {}).get("benchmark")]
    report = build_report(rows, config)
    pngs = _plots(rows, report, folder) + write_report_plots(_judged(rows), folder)
    (folder / "report.json").write_text(json.dumps(report, indent=1, default=str) + "\n")
    (folder / "report.md").write_text(_markdown(report, pngs))
    return report, [folder / "report.json", folder / "report.md", *pngs]
