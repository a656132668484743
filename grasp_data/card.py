"""The dataset card ``<out>/README.md`` and its class histogram, from the object summaries."""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import numpy as np

from cell.taxonomy import GRASP_CLASSES
from grasp_data.grasps import SOURCES
from grasp_data.store import complete_objects, objects_dir


def split_summaries(out: Path, split: str) -> list[dict]:
    return [json.loads((objects_dir(out, split) / n / "object.json").read_text())
            for n in complete_objects(out, split)]


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    from trial.log_io import code_revision

    out = {"python": platform.python_version()}
    for package in ("numpy", "torch", "numba", "drake", "trimesh"):
        try:
            out[package] = version(package)
        except PackageNotFoundError:
            out[package] = "not installed"
    out["code"] = code_revision()
    return out


RUNS_FILE = "runs.json"


def record_run(out: Path, split: str, command: str, wall_s: float, made: int,
               failed: int, run_id: str | None = None, finished: bool = True) -> list[dict]:
    """Record one run of the app in ``<out>/<split>/runs.json``: appended, or with ``run_id``
    the entry of that id updated (the app updates its entry after every object, so a run
    killed before its end keeps the wall time and objects it had; ``finished`` False marks it
    as still running, which a kill leaves standing). Returns every run so far."""
    path = Path(out) / split / RUNS_FILE
    runs = [r for r in load_runs(out, split) if run_id is None or r.get("id") != run_id]
    entry = {"finished": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()) if finished
             else None, "command": command, "wall_s": round(float(wall_s), 1),
             "made": int(made), "failed": int(failed)}
    if run_id is not None:
        entry["id"] = run_id
    runs.append(entry)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(runs, indent=1) + "\n")
    tmp.replace(path)
    return runs


def load_runs(out: Path, split: str) -> list[dict]:
    path = Path(out) / split / RUNS_FILE
    return json.loads(path.read_text()) if path.is_file() else []


def _runs_line(runs: list[dict]) -> str:
    if not runs:
        return "runs: not recorded"
    total = sum(r["wall_s"] for r in runs) / 60.0
    each = "; ".join(f"`{r['command']}` {r['wall_s'] / 60:.1f} min ({r['made']} made, "
                     f"{r['failed']} failed"
                     + (", stopped before its end" if r.get("finished", "") is None else "")
                     + ")" for r in runs)
    return f"all {len(runs)} runs: {total:.1f} min of wall time ({each})"


def pooled_shapes(rows: list[dict]) -> dict | None:
    """The split's grasp shapes pooled over its objects (``pipeline.shape_summary``): shares
    from above / the side / below, the palm gap's quantiles [m], the palm-contact share; None
    for data made before these were recorded."""
    from planner.grasp_stats import APPROACH_KINDS, GAP_QUANTILES

    rows = [r for r in rows if "approach_counts" in r]
    if not rows:
        return None
    counts = np.array([[r["approach_counts"][k] for k in APPROACH_KINDS] for r in rows]).sum(0)
    n = int(counts.sum())
    gaps = np.concatenate([np.asarray(r["palm_gaps_mm"], float) for r in rows]) * 1e-3
    return {"n": n, **{f"from_{k}": counts[i] / max(n, 1) for i, k in enumerate(APPROACH_KINDS)},
            "palm_gap_m": ({f"q{int(p * 100)}": float(np.quantile(gaps, p))
                            for p in GAP_QUANTILES} if len(gaps) else None),
            "palm_contact": sum(r["palm_contacts"] for r in rows) / max(n, 1)}


def split_shapes(out: Path, split: str) -> dict | None:
    """The split's grasp shapes and class shares in the layout of the benchmark's pooled
    shapes (``experiment.grasp_shapes.pool_shapes``: shares from above / the side / below, palm
    gap quantiles [mm], palm-contact share, class shares), with the split and its object count;
    None without complete objects or with data made before the shapes were recorded."""
    rows = split_summaries(Path(out), split)  # [] without complete objects
    shapes = pooled_shapes(rows)
    if shapes is None:
        return None
    total = np.array([[r["grasps_per_class"][c] for c in GRASP_CLASSES] for r in rows]).sum(0)
    gap = shapes["palm_gap_m"] or {}
    return {"split": split, "objects": len(rows), "n": shapes["n"],
            **{k: float(shapes[k]) for k in ("from_above", "from_side", "from_below")},
            "palm_gap_mm": {k: v * 1e3 for k, v in gap.items()},
            "palm_contact": float(shapes["palm_contact"]),
            "classes": {name: float(total[i] / max(total.sum(), 1))
                        for i, name in enumerate(GRASP_CLASSES)}}


def shape_lines(rows: list[dict]) -> list[str]:
    """The card's lines on the grasp shapes of a split."""
    shapes = pooled_shapes(rows)
    if shapes is None:
        return ["- grasp shapes: not recorded (data made before they were)"]
    gap = shapes["palm_gap_m"] or {}
    quantiles = ", ".join(f"{k[1:]} % {v * 100:.1f} cm" for k, v in gap.items())
    return [f"- approach (upright table): from above {shapes['from_above']:.1%}, from the side "
            f"{shapes['from_side']:.1%}, from below {shapes['from_below']:.1%}",
            f"- palm contact: {shapes['palm_contact']:.1%} of the grasps; palm-to-surface gap "
            f"quantiles: {quantiles}"]


def class_histogram(totals: dict[str, np.ndarray], path: Path) -> Path:
    """Bars of the grasps per taxonomy class, one colour per split (``totals``: split ->
    counts per class of ``GRASP_CLASSES``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / max(len(totals), 1)
    for si, (split, total) in enumerate(totals.items()):
        ax.bar(np.arange(len(GRASP_CLASSES)) + si * width, total, width, label=split)
    ax.set_xticks(np.arange(len(GRASP_CLASSES)) + width * (len(totals) - 1) / 2)
    ax.set_xticklabels(GRASP_CLASSES, rotation=30, ha="right")
    ax.set_ylabel("number of grasps")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title("grasps per taxonomy class")
    if totals:
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)


def write_card(out: Path, command: str, run_wall_s: dict[str, float], seed: int) -> Path:
    """Write ``README.md`` and ``class_histogram.png`` for every split under ``out``."""
    out = Path(out)
    splits = [s for s in ("train", "val", "test") if complete_objects(out, s)]
    lines = ["# Multi-FinGAN training data", "",
             "Made by `apps/make_grasp_data.py` (views: the twin's D435 and the trial's "
             "perception; grasps: sampler and simulated annealing, closed, evaluated, force "
             "closure only; classes: `planner.taxonomy`). Layout: `grasp_data/store.py`.", "",
             f"Command: `{command}`", "", f"Seed: {seed}", "",
             "Versions: " + ", ".join(f"{k} {v}" for k, v in _versions().items()), ""]
    totals: dict[str, np.ndarray] = {}
    for split in splits:
        rows = split_summaries(out, split)
        per_class = np.array([[r["grasps_per_class"][c] for c in GRASP_CLASSES] for r in rows])
        total = per_class.sum(axis=0)
        kept = {s: sum(r["kept_by_source"].get(s, 0) for r in rows) for s in SOURCES}
        grasps = np.array([r["grasps"] for r in rows])
        views_ok = sum(r["views_ok"] for r in rows)
        views = sum(r["views"] for r in rows)
        wall = sum(r["timings_s"]["total"] for r in rows)
        short = [r["name"] for r in rows if r["grasps"] < r["grasps_target"]]
        lines += [f"## {split}", "",
                  f"- objects: {len(rows)} ({', '.join(sorted({r['set'] for r in rows}))})",
                  f"- views: {views_ok} usable of {views}",
                  f"- grasps: {int(grasps.sum())} (per object median {np.median(grasps):.0f}, "
                  f"min {grasps.min()}, max {grasps.max()}); "
                  f"{len(short)} objects below the target"
                  + (f": {', '.join(short[:20])}" + (" ..." if len(short) > 20 else "")
                     if short else ""),
                  "- source mix: " + ", ".join(f"{s} {n}" for s, n in kept.items()),
                  f"- object time (sum over objects): {wall / 60:.1f} min; this run's wall "
                  f"time: {run_wall_s.get(split, 0.0) / 60:.1f} min; "
                  + _runs_line(load_runs(out, split)), "",
                  "| class | grasps | share | objects with it |", "|---|---|---|---|"]
        for ci, name in enumerate(GRASP_CLASSES):
            share = total[ci] / max(total.sum(), 1)
            with_it = int(sum(r["class_vector"][ci] for r in rows))
            lines.append(f"| {name} | {int(total[ci])} | {share:.1%} | {with_it} |")
        lines += ["", *shape_lines(rows), ""]
        totals[split] = total
    class_histogram(totals, out / "class_histogram.png")
    lines += ["![grasps per class](class_histogram.png)", ""]
    path = out / "README.md"
    path.write_text("\n".join(lines))
    return path
