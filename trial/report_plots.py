"""The trial log as pictures (``apps/trial_report.py --plots DIR``), one PNG each:

- ``success_by_source_and_set.png``: success rate per grasp source (camera and oracle perception,
  twin and hardware kept apart, as ``trial.stats.station_mode``/``mode`` do) and object set, with
  Wilson 95 % intervals and n over each bar;
- ``grasp_quality.png``: histograms of the executed grasp's epsilon and interpenetration [cm^3]
  per source;
- ``stage_times.png``: box plots of each stage's wall time [s] per source.

Trials stopped by a signal (``aborted``) are no verdict and are left out of the success rates.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from trial.stats import DERIVED, success_table
from trial.stop import ABORTED_STAGE

__all__ = ["write_report_plots"]

_log = logging.getLogger(__name__)

STAGE_ORDER = ("perception", "completion", "grasp_source", "evaluation", "planning",
               "execution", "judge")


def _mode(row) -> str:
    return DERIVED["mode"](row)


def write_report_plots(rows: Sequence, folder: str | Path) -> list[Path]:
    """Write the PNGs of ``rows`` (``trial.log.TrialRow``) into ``folder``; their paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = list(rows)
    written = []

    # Success by source and set, Wilson intervals.
    table = success_table(rows, by=("mode", "object_set"), totals=False)
    fig, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(table) + 2), 4))
    if table:
        labels = [f"{r.group['mode']}\n{r.group['object_set']}" for r in table]
        rates = np.array([r.rate for r in table])
        low = rates - np.array([r.low for r in table])
        high = np.array([r.high for r in table]) - rates
        x = np.arange(len(table))
        ax.bar(x, rates, yerr=[low, high], capsize=4, color="tab:blue", alpha=0.8)
        for xi, r in zip(x, table, strict=True):
            ax.text(xi, 1.02, f"{r.successes}/{r.n}", ha="center", fontsize=8)
        ax.set_xticks(x, labels, fontsize=7)
    else:
        ax.text(0.5, 0.5, "no trial with a verdict", ha="center", transform=ax.transAxes)
    ax.set_ylim(0, 1.1)
    ax.set_ylabel("success rate (Wilson 95 %)")
    ax.set_title("success by grasp source and object set")
    fig.tight_layout()
    written.append(_save(fig, folder / "success_by_source_and_set.png", plt))

    # Executed grasps' epsilon and interpenetration per source.
    executed = [r for r in rows if r.epsilon is not None]
    modes = sorted({_mode(r) for r in executed})
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, (key, label) in zip(axes, (("epsilon", "epsilon of the executed grasp"),
                                       ("interpenetration", "its interpenetration [cm^3]")),
                                strict=True):
        values = [[(r.epsilon if key == "epsilon" else (r.interpenetration or 0.0) * 1e6)
                   for r in executed if _mode(r) == m] for m in modes]
        if any(values):
            ax.hist(values, bins=12, label=modes)
            ax.legend(fontsize=7)
        else:
            ax.text(0.5, 0.5, "no executed grasp", ha="center", transform=ax.transAxes)
        ax.set_xlabel(label)
        ax.set_ylabel("trials")
    fig.tight_layout()
    written.append(_save(fig, folder / "grasp_quality.png", plt))

    # Stage times per source.
    modes = sorted({_mode(r) for r in rows})
    stages = [s for s in STAGE_ORDER if any(s in (r.stage_times or {}) for r in rows)]
    fig, ax = plt.subplots(figsize=(max(6.0, 1.4 * len(stages) + 2), 4))
    width = 0.8 / max(1, len(modes))
    for i, mode in enumerate(modes):
        data = [[r.stage_times[s] for r in rows if _mode(r) == mode and s in r.stage_times]
                for s in stages]
        positions = np.arange(len(stages)) + (i - (len(modes) - 1) / 2) * width
        keep = [(p, d) for p, d in zip(positions, data, strict=True) if d]
        if keep:
            box = ax.boxplot([d for _, d in keep], positions=[p for p, _ in keep],
                             widths=width * 0.9, patch_artist=True)
            for patch in box["boxes"]:
                patch.set_facecolor(f"C{i}")
            ax.plot([], [], color=f"C{i}", label=mode, linewidth=6)
    ax.set_xticks(np.arange(len(stages)), stages, fontsize=8)
    ax.set_ylabel("wall time [s]")
    ax.set_yscale("log")
    ax.set_title("time per stage")
    if modes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    written.append(_save(fig, folder / "stage_times.png", plt))
    aborted = sum(1 for r in rows if r.failed_stage == ABORTED_STAGE)
    if aborted:
        _log.info("%d aborted trials left out of the success rates", aborted)
    return written


def _save(fig, path: Path, plt) -> Path:
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
