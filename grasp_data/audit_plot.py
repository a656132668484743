"""The physics audit's picture (``grasp_data.audit_report``): one PNG of bars with Wilson 95 %
intervals, successes/grasps over each bar, per taxonomy class, approach, object set, the data's
epsilon bin, palm contact and whether the object tipped settling, and the failures by reason
(integer counts)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["write_audit_plot"]

PANELS = (("class_name", "taxonomy class"), ("approach", "approach"), ("set", "object set"),
          ("epsilon_bin", "data's epsilon"), ("palm", "palm contact"),
          ("settle", "how the object settled"))
COUNT_LABEL = "number of"
"""How a y axis of counts is labelled (its ticks are integers)."""


def _bars(ax, groups: list[dict], title: str) -> None:
    if not groups:
        ax.text(0.5, 0.5, "no audited grasp", ha="center", transform=ax.transAxes)
    else:
        x = np.arange(len(groups))
        rates = np.array([g["rate"] for g in groups])
        err = [rates - np.array([g["low"] for g in groups]),
               np.array([g["high"] for g in groups]) - rates]
        ax.bar(x, rates, 0.7, yerr=err, capsize=3, color="C0")
        for xi, g in zip(x, groups, strict=True):
            ax.text(xi, 1.03, f"{g['successes']}/{g['n']}", ha="center", fontsize=7)
        ax.set_xticks(x, [str(g["group"]) for g in groups], rotation=30, ha="right",
                      fontsize=8)
    ax.set_ylim(0, 1.12)
    ax.set_ylabel("success rate (Wilson 95 %)", fontsize=8)
    ax.set_title(f"by {title}", fontsize=9)


def write_audit_plot(report: dict, path: str | Path) -> Path:
    """Write the report's PNG to ``path``; returns it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, axes = plt.subplots(2, 4, figsize=(16, 7.5), layout="constrained")
    for ax, (field, title) in zip(axes.flat, PANELS, strict=False):
        _bars(ax, report["groups"][field], title)
    axes.flat[-1].set_axis_off()
    ax = axes.flat[len(PANELS)]
    failures = report["failures"]
    if failures:
        y = np.arange(len(failures))
        ax.barh(y, list(failures.values()), color="C3")
        ax.set_yticks(y, list(failures), fontsize=8)
        ax.invert_yaxis()
    else:
        ax.text(0.5, 0.5, "no failure", ha="center", transform=ax.transAxes)
    ax.set_xlabel(f"{COUNT_LABEL} grasps", fontsize=8)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title("failures by reason", fontsize=9)
    n, wins = report["n"], report["successes"]
    overall = (f"{wins}/{n} = {report['rate']:.0%} held (Wilson 95 % [{report['low']:.0%}, "
               f"{report['high']:.0%}])" if n else "nothing audited yet")
    fig.suptitle(f"physics audit of the grasp data, {report['split']}: {overall}\n"
                 "(successes/grasps over each bar)", fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
