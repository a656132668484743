"""The trial log as pictures (``apps/trial_report.py --plots DIR``), one PNG each:

- ``success_by_source_and_set.png``: success rate per grasp source (camera and oracle perception,
  twin and hardware kept apart, as ``trial.stats.station_mode``/``mode`` do; one colour each,
  with a legend) and object set, with Wilson 95 % intervals and successes/trials over each bar;
- ``grasp_quality.png``: histograms of the executed grasp's epsilon and interpenetration [cm^3]
  per source;
- ``stage_times.png``: box plots of each stage's wall time [s] per source, every trial a dot
  (stages under a millisecond are named in the title instead).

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
MIN_STAGE_S = 1e-3
"""[s] stages whose median is below this are named in the title, not drawn (the judge's
microseconds would stretch the log axis over decades no other stage uses)."""
COUNT_LABEL = "number of"
"""How a y axis of counts is labelled (its ticks are integers)."""


def _mode(row) -> str:
    return DERIVED["mode"](row)


def write_report_plots(rows: Sequence, folder: str | Path) -> list[Path]:
    """Write the PNGs of ``rows`` (``trial.log.TrialRow``) into ``folder``; their paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = list(rows)
    written = []

    # Success by source and set, Wilson intervals: one colour per source, sets along x.
    table = success_table(rows, by=("mode", "object_set"), totals=False)
    modes = sorted({r.group["mode"] for r in table})
    sets = sorted({r.group["object_set"] for r in table})
    fig, ax = plt.subplots(figsize=(max(6.0, 1.3 * len(table) + 2.5), 4.4),
                           layout="constrained")
    if table:
        width = 0.8 / len(modes)
        for i, mode in enumerate(modes):
            mine = [r for r in table if r.group["mode"] == mode]
            x = np.array([sets.index(r.group["object_set"]) for r in mine]) \
                + (i - (len(modes) - 1) / 2) * width
            rates = np.array([r.rate for r in mine])
            low = rates - np.array([r.low for r in mine])
            high = np.array([r.high for r in mine]) - rates
            ax.bar(x, rates, width * 0.9, yerr=[low, high], capsize=4, color=f"C{i}",
                   label=mode)
            for xi, r in zip(x, mine, strict=True):
                ax.text(xi, 1.03, f"{r.successes}/{r.n}", ha="center", fontsize=8)
        ax.set_xticks(np.arange(len(sets)), sets, fontsize=10)
        ax.legend(fontsize=8, loc="lower right")
    else:
        ax.text(0.5, 0.5, "no trial with a verdict", ha="center", transform=ax.transAxes)
    ax.set_ylim(0, 1.12)
    ax.set_xlabel("object set")
    ax.set_ylabel("success rate (Wilson 95 %)")
    ax.set_title("success by grasp source and object set\n(successes/trials over each bar)",
                 fontsize=10)
    written.append(_save(fig, folder / "success_by_source_and_set.png", plt))

    # Executed grasps' epsilon and interpenetration per source.
    executed = [r for r in rows if r.epsilon is not None]
    modes = sorted({_mode(r) for r in executed})
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.0), layout="constrained")
    for ax, (key, label) in zip(axes, (("epsilon", "epsilon [-]"),
                                       ("interpenetration", "interpenetration [cm^3]")),
                                strict=True):
        values = [[(r.epsilon if key == "epsilon" else (r.interpenetration or 0.0) * 1e6)
                   for r in executed if _mode(r) == m] for m in modes]
        if any(values):
            ax.hist(values, bins=12, label=modes, color=[f"C{i}" for i in range(len(modes))])
            ax.legend(fontsize=8)
        else:
            ax.text(0.5, 0.5, "no executed grasp", ha="center", transform=ax.transAxes)
        ax.set_xlabel(label)
        ax.set_ylabel(f"{COUNT_LABEL} trials")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    fig.suptitle("the executed grasp's quality on the estimated mesh, per grasp source")
    written.append(_save(fig, folder / "grasp_quality.png", plt))

    # Stage times per source: boxes and every trial's time as a dot, in the source's colour.
    modes = sorted({_mode(r) for r in rows})
    times = {s: [r.stage_times[s] for r in rows if s in (r.stage_times or {})]
             for s in STAGE_ORDER}
    stages = [s for s in STAGE_ORDER if times[s] and np.median(times[s]) >= MIN_STAGE_S]
    quick = [s for s in STAGE_ORDER if times[s] and s not in stages]
    fig, ax = plt.subplots(figsize=(max(6.0, 1.4 * len(stages) + 2), 4.2),
                           layout="constrained")
    width = 0.8 / max(1, len(modes))
    rng = np.random.default_rng(0)
    for i, mode in enumerate(modes):
        data = [[r.stage_times[s] for r in rows if _mode(r) == mode and s in r.stage_times]
                for s in stages]
        positions = np.arange(len(stages)) + (i - (len(modes) - 1) / 2) * width
        keep = [(p, d) for p, d in zip(positions, data, strict=True) if d]
        if keep:
            box = ax.boxplot([d for _, d in keep], positions=[p for p, _ in keep],
                             widths=width * 0.9, patch_artist=True, showfliers=False)
            for patch in box["boxes"]:
                patch.set_facecolor(f"C{i}")
                patch.set_alpha(0.4)
            for p, d in keep:
                ax.scatter(p + rng.uniform(-0.25, 0.25, len(d)) * width, d, s=10,
                           color=f"C{i}", zorder=3)
            ax.plot([], [], color=f"C{i}", label=mode, linewidth=6)
    ax.set_xticks(np.arange(len(stages)), stages, fontsize=9)
    ax.set_ylabel("wall time [s]")
    ax.set_yscale("log")
    ax.set_title("time per stage" + (f" ({', '.join(quick)} under {MIN_STAGE_S * 1e3:.0f} ms: "
                                     "not shown)" if quick else ""))
    if modes:
        ax.legend(fontsize=8)
    written.append(_save(fig, folder / "stage_times.png", plt))
    aborted = sum(1 for r in rows if r.failed_stage == ABORTED_STAGE)
    if aborted:
        _log.info("%d aborted trials left out of the success rates", aborted)
    return written


def _save(fig, path: Path, plt) -> Path:
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
