"""``report.md`` from the report's dict (``experiment.report.build_report``)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["markdown"]


def _fmt(pair, digits=3) -> str:
    return "—" if pair is None else f"{pair[0]:.{digits}f} ± {pair[1]:.{digits}f}"


def _p(value) -> str:
    return "n/a" if value is None else f"{value:.3g}"


def _seconds(value) -> str:
    return "—" if value is None else f"{value:.2f}"


def _share(value) -> str:
    return "—" if value is None else f"{value:.0%}"


def _values(values, show=str) -> str:
    return ", ".join(show(v) for v in values) if values else "—"


def _settings(report: dict) -> list[str]:
    lines = ["## Settings", "",
             "| source | units | views per unit | grasps per view | SA iterations | "
             "checkpoint | checkpoint epochs |", "|---|---|---|---|---|---|---|"]
    for source, s in report["settings"].items():
        learned = source.startswith("multifingan")
        full = " (full schedule)" if s.get("sa_full_schedule") == [True] else ""
        lines.append(
            f"| {source} | {s['units']} | {_values(s.get('views'))} | "
            f"{_values(s.get('grasps_per_view')) if learned else 'one SA run (first view)'} | "
            f"{_values(s.get('sa_iterations')) + full if not learned else '—'} | "
            f"{_values(s.get('checkpoint'), lambda v: f'`{v}`')} | "
            f"{_values(s.get('checkpoint_epochs'))} |")
    return lines + [""]


def _table_one(report: dict) -> list[str]:
    lines = ["## Table I: grasp quality and sampling time", "",
             f"Per unit: {', '.join(map(str, report['views'])) or '—'} rendered views; the "
             "mean of the 10 best grasps by ε, evaluated with close-hand on the true mesh "
             "(no table, as the paper); p: one-sided Wilcoxon signed-rank over the units paired "
             "with SA.", "",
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
    lines += ["", "## Table I as the trial filters", "",
              "Only the grasps the trial would try: the hand, at the source's posture, above "
              "the true table at the grasp and the pre-grasp pose; closed on the true mesh with "
              "the table stopping the fingers. A unit without such a grasp counts ε 0. p as "
              "above.", "",
              "| set | source | units (ok) | table-feasible grasps | feasible share (units) | "
              "top-10 ε | top-10 interp. [cm³] | FC share | p(ε > SA) | p(interp. < SA) |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for object_set, cell in report["table_one_trial"].items():
        for source, t in cell.items():
            vs = t.get("vs_sa", {})
            lines.append(
                f"| {object_set} | {source} | {t['units']} ({t['units_ok']}) | "
                f"{t['feasible']}/{t['grasps']} | {_fmt(t['feasible_share'], 2)} | "
                f"{_fmt(t['eps10'])} | {_fmt(t['int10_cm3'], 2)} | {_fmt(t['fc_share'], 2)} | "
                f"{_p(vs.get('p_eps_greater'))} | {_p(vs.get('p_int_less'))} |")
    return lines


def _shapes(report: dict) -> list[str]:
    lines = ["", "## Grasp shapes (Table I grasps)", ""]
    if not report["shapes"]:
        return lines + ["No unit recorded its grasps' shapes."]
    lines += ["Every Table I grasp after close-hand on the true mesh, pooled over the source's "
              "units. Approach against the world's up (above / below: within 45° of straight "
              "down / up); palm gap: the palm's least distance to the true mesh; palm contact: "
              "a contact on the palm; classes: the taxonomy rule on the closed posture.", "",
              "| source | units | grasps | above | side | below | palm gap q10 / q25 / q50 / "
              "q75 / q90 [mm] | palm contact | classes |", "|---|---|---|---|---|---|---|---|---|"]
    data = report.get("data_shapes")
    rows = list(report["shapes"].items())
    if data:
        rows.append((f"training data ({data['split']} split)", {**data, "units":
                                                                f"{data['objects']} objects"}))
    for source, s in rows:
        gap = " / ".join(f"{v:.1f}" for v in s["palm_gap_mm"].values())
        classes = ", ".join(f"{name} {share:.0%}" for name, share in s["classes"].items()
                            if share > 0)
        lines.append(f"| {source} | {s['units']} | {s['n']} | {_share(s['from_above'])} | "
                     f"{_share(s['from_side'])} | {_share(s['from_below'])} | {gap} | "
                     f"{_share(s['palm_contact'])} | {classes} |")
    if not data:
        lines += ["", "The training data's shapes are not in this report (no complete split "
                      "under the benchmark's `--data`)."]
    return lines


def _table_two_three(report: dict) -> list[str]:
    lines = ["", "## Table II: ablations on EGAD", ""]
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
    lines += _variants(report)
    lines += ["", "## Goals", "",
              "A goal that a source is better than SA is met only when its one-sided p < "
              f"{report['alpha']} (p —: no test, under 2 pairs or every pair equal).", "",
              "| goal | met | p | figure |", "|---|---|---|---|"]
    for goal, g in report["goals"].items():
        lines.append(f"| {goal} | {'yes' if g['met'] else '**no**'} | "
                     f"{'—' if g.get('p') is None else _p(g['p'])} | {g['figure']} |")
    return lines


def _variants(report: dict) -> list[str]:
    lines = ["", "## The full model against its variants (every set)", ""]
    if not report.get("variants"):
        return lines + ["No variant checkpoints in this run (`--variant NAME=CHECKPOINT`, e.g. "
                        "the network untrained: `apps/train_multifingan.py --untrained`)."]
    lines += ["Paired by unit (same object, pose, views and placement); p one-sided for the "
              "full model: physics by the exact McNemar test, ε by the Wilcoxon test.", "",
              "| variant | set | physics pairs | full | variant | McNemar p | Fisher p | "
              "top-10 ε full | variant | p | top-10 ε as the trial filters, full | variant | p |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for variant, entry in report["variants"].items():
        for object_set, c in entry.items():
            paper, table = c["eps10_paper"], c["eps10_table"]
            lines.append(
                f"| {variant} | {object_set} | {c['pairs']} | {c['full_successes']} | "
                f"{c['variant_successes']} | {_p(c['p_mcnemar_full_greater'])} | "
                f"{_p(c['p_fisher_full_greater'])} | {_fmt(paper['full'])} | "
                f"{_fmt(paper['variant'])} | {_p(paper['p_full_greater'])} | "
                f"{_fmt(table['full'])} | {_fmt(table['variant'])} | "
                f"{_p(table['p_full_greater'])} |")
    return lines


def _executed(report: dict) -> list[str]:
    lines = ["", "## Executed grasps", "",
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
    return lines


def markdown(report: dict, pngs: list[Path]) -> str:
    """The report as Markdown: settings, both Table I's, the shapes, Tables II and III, the
    goals, the failure stages, the executed grasps, the success grid and the figures."""
    lines = ["# Benchmark report", "",
             f"{report['units']} units; sources {', '.join(report['sources'])}; sets "
             f"{', '.join(report['sets'])}.", ""]
    lines += _settings(report) + _table_one(report) + _shapes(report)
    lines += _table_two_three(report)
    lines += ["", "## Failure stages", ""]
    for source, counts in report["failures"].items():
        lines.append(f"- {source}: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    if report["no_usable_view"]:
        lines.append("- units without grasps (no usable view, or the source found none; left "
                     "out of Table I): " + ", ".join(
            f"{k} {v}" for k, v in report["no_usable_view"].items()))
    if report.get("executed"):
        lines += _executed(report)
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
