"""The benchmark's report, from the trial log's unit rows: ``report.json``, ``report.md`` and
PNGs.

- **The settings** of each source: its units, views per unit, grasps per view, SA's
  iterations, Multi-FinGAN's checkpoint and its recorded epochs (``report_tables.settings``).
- **Table I** (per set and source): the mean +- std over units of the top-10 epsilon and
  interpenetration, the force-closure share, the median sampling and evaluation times. Each
  learned source is paired with ``sa`` unit by unit (same object, same pose, same views):
  one-sided Wilcoxon signed-rank p for epsilon greater and for interpenetration smaller, and
  the median over the pairs of SA's sampling time over the source's.
- **Table I as the trial filters** (``table_one_trial``): the same of the grasps whose hand
  stays above the true table (``experiment.table_one``), with their count and share.
- **Grasp shapes** of the Table I grasps per source, pooled over units (``shapes``), beside the
  training data's (``data_shapes``, the train split's card) where the app gives them.
- **Table II** (EGAD): each ablation checkpoint (``multifingan:<name>``) against the full model,
  when the run has any.
- **Variants** (every set): each other checkpoint run beside the full model (``--variant``,
  e.g. the network untrained), paired by unit: physics success with the exact McNemar test,
  the top-10 epsilon with the Wilcoxon test, each one-sided for the full model
  (``table_variants``).
- **Table III analogue**: each source's physics success rate with its Wilson 95 % interval,
  overall and per set; a one-sided Fisher exact test against ``sa``; the median shape-completion,
  sampling, evaluation and planning times of its trials.
- Fig. 5-style histograms, the per-object success grid, the failure stages.
- The executed grasps (``executed``): from above or from the side, hand links at the grip,
  grips touching nothing, force closure, each with its successes (why the trials failed).
- The project's goals, each met or not, with the figure and the p behind it: a goal that a
  source is better than SA is met only at one-sided p < alpha (``experiment.report_goals``).

Units whose physics trial did not run (``not_run``) or was aborted are left out of the success
rates; units without grasps (no usable view, or the source found none) are left out of Table I
and counted.
"""

from __future__ import annotations

import json
import logging
from collections import Counter
from pathlib import Path

import numpy as np

from experiment.report_goals import GOALS, goals
from experiment.report_markdown import markdown
from experiment.report_tables import (
    BASELINE,
    EXCLUDED_STAGES,
    LEARNED,
    executed,
    failure,
    judged,
    pose_of,
    quality_of,
    settings,
    shapes,
    source_of,
    table_one,
    table_three,
    table_two,
    table_variants,
)

__all__ = ["EXCLUDED_STAGES", "GOALS", "build_report", "write_report"]

_log = logging.getLogger(__name__)


def build_report(rows, config=None, data_shapes: dict | None = None) -> dict:
    """The report as a dict (module docstring) of the unit rows ``rows``; ``data_shapes``: the
    training data's grasp shapes (``grasp_data.card.split_shapes``) to compare the generated
    ones with, or None."""
    rows = [r for r in rows if (r.extra or {}).get("benchmark")]
    sources = sorted({source_of(r) for r in rows},
                     key=lambda s: (s != LEARNED, s != BASELINE, s))
    sets = sorted({r.object_set for r in rows})
    paper = table_one(rows, sources, sets, "paper")
    three = table_three(rows, sources, sets)
    shaped = shapes(rows, sources)
    variants = table_variants(rows, sets)
    objects = sorted({(r.object_set, r.object_name) for r in rows})
    grid = {f"{s}/{n}": {f"{source_of(r)}/pose{pose_of(r)}": (
        "success" if r.success else (r.failed_stage or "failed"))
        for r in rows if (r.object_set, r.object_name) == (s, n)} for s, n in objects}
    return {
        "config": None if config is None else {k: v for k, v in vars(config).items()},
        "units": len(rows), "sources": sources, "sets": sets,
        "settings": settings(rows, sources),
        "views": sorted({quality_of(r).get("views") for r in rows} - {None}),
        "no_usable_view": dict(Counter(source_of(r) for r in rows
                                       if quality_of(r).get("status") != "ok")),
        "table_one": paper, "table_one_trial": table_one(rows, sources, sets, "table"),
        "shapes": shaped, "data_shapes": data_shapes, "table_two": table_two(rows),
        "table_three": three,
        "variants": variants,
        "failures": {s: dict(Counter(failure(r) for r in judged(rows)
                                     if source_of(r) == s).most_common()) for s in sources},
        "executed": executed(rows, sources), "success_grid": grid,
        "alpha": GOALS["alpha"], "goals": goals(paper, three, variants, shaped, data_shapes)}


def _plots(rows, report: dict, folder: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch
    from matplotlib.ticker import MaxNLocator

    written = []
    sources = report["sources"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
    for ax, (key, label) in zip(axes, (("eps10", "top-10 epsilon [-]"),
                                       ("int10_cm3", "top-10 interpenetration [cm^3]")),
                                strict=True):
        values = [[quality_of(r)[key] for r in rows
                   if source_of(r) == s and quality_of(r).get("status") == "ok"] for s in sources]
        if any(values):
            ax.hist(values, bins=12, label=sources,
                    color=[f"C{i}" for i in range(len(sources))])
            ax.legend(fontsize=8)
        ax.set_xlabel(label)
        ax.set_ylabel("number of units")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    fig.suptitle("Fig. 5 analogue: the top-10 grasps of each unit, per grasp source")
    written.append(folder / "fig5_histograms.png")
    fig.savefig(written[-1], dpi=90)
    plt.close(fig)

    grid = report["success_grid"]
    columns = sorted({c for cells in grid.values() for c in cells})
    if grid and columns:
        codes = {"success": 2, None: 0}
        data = np.array([[codes.get(cells.get(c), 1) for c in columns]
                         for cells in grid.values()], dtype=float)
        colours = ["#dddddd", "#d9534f", "#5cb85c"]
        fig, ax = plt.subplots(figsize=(3.0 + 0.5 * len(columns), 1.6 + 0.22 * len(grid)))
        ax.imshow(data, cmap=ListedColormap(colours), vmin=0, vmax=2, aspect="auto")
        ax.set_xticks(range(len(columns)), columns, rotation=45, ha="right", fontsize=8)
        ax.set_yticks(range(len(grid)), list(grid), fontsize=8)
        ax.set_title("trial outcome per object, source and pose", fontsize=10)
        ax.legend(handles=[Patch(color=c, label=t) for c, t in
                           zip(colours[::-1], ("success", "failure", "not run"), strict=True)],
                  loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
        written.append(folder / "success_grid.png")
        # Sized by the labels, whatever their number and length: the saved area is what is
        # drawn.
        fig.savefig(written[-1], dpi=90, bbox_inches="tight", pad_inches=0.1)
        plt.close(fig)
    return written


def write_report(rows, folder: Path, config=None, data_shapes: dict | None = None
                 ) -> tuple[dict, list[Path]]:
    """Write ``report.json``, ``report.md`` and the PNGs into ``folder``; the report and the
    files written (``data_shapes``: as :func:`build_report`)."""
    from trial.report_plots import write_report_plots

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = [r for r in rows if (r.extra or {}).get("benchmark")]
    report = build_report(rows, config, data_shapes)
    pngs = _plots(rows, report, folder) + write_report_plots(judged(rows), folder)
    (folder / "report.json").write_text(json.dumps(report, indent=1, default=str) + "\n")
    (folder / "report.md").write_text(markdown(report, pngs))
    return report, [folder / "report.json", folder / "report.md", *pngs]
