"""Benchmark (not a test): object segmentation on the twin's renders.

Usage (from the repository root):
    .venv/bin/python benchmarks/bench_segmentation.py [--egad 4] [--repeat 5] [--seed 0]

Renders the 9 primitives (every other non-sphere lying on its side) and ``--egad`` EGAD-like
objects (materialized into a temporary folder) at seeded random resting poses, segments each
frame ``--repeat`` times and prints per object the pixel precision / recall against the label
image and the median time per phase; then the median over all objects.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

from objects import (
    PRIMITIVES,
    CollisionConfig,
    EgadConfig,
    ObjectSetConfig,
    materialize_objects,
    primitive_mesh,
)
from perception import SegmentationConfig, segment_object, valid_depth
from perception.twin import (
    label_precision_recall,
    object_vertices,
    render_twin_frame,
    resting_pose_yaml,
)
from station.scenario import load_scenario
from station.scene_object import ObjectPlacementError
from trial.cli import run_app, summary

PHASES = ("points", "plane", "filter", "cluster", "crop", "total")


def _objects(egad_count: int, folder: Path):
    """``(set, name, vertices, root, lying)`` of every object to render."""
    rows = [("primitives", p.name, primitive_mesh(p).vertices, None,
             p.shape != "sphere" and i % 2 == 1) for i, p in enumerate(PRIMITIVES)]
    if egad_count:
        made = materialize_objects(ObjectSetConfig(
            root=folder / "source", sets=("egad",), limit=egad_count, workers=1,
            egad=EgadConfig(count=egad_count), collision=CollisionConfig(method="convex_hull")))
        rows += [("egad", r.name, object_vertices(r), folder / "source", False)
                 for r in made.records]
    return rows


def _frame(set_name, name, vertices, root, lying, rng):
    root_yaml = f", root: {root}" if root is not None else ""
    for _ in range(20):
        pose = resting_pose_yaml(vertices, rng, lying=lying)
        data = f"object: {{set: {set_name}, name: {name}{root_yaml}, X_WO: {pose}}}"
        try:
            return render_twin_frame(load_scenario(data=data))
        except ObjectPlacementError:
            continue
    raise SystemExit(f"no free pose for {name}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument("--egad", type=int, default=4, help="EGAD-like objects to add")
    parser.add_argument("--repeat", type=int, default=5, help="segmentations per frame")
    parser.add_argument("--seed", type=int, default=0, help="seed of the object poses")
    args = parser.parse_args(argv)
    config = SegmentationConfig()
    rng = np.random.default_rng(args.seed)
    totals = {phase: [] for phase in PHASES}
    print(f"{'object':22s} {'prec':>7s} {'recall':>7s} {'points':>7s} "
          + " ".join(f"{p:>8s}" for p in PHASES) + "  [ms, median]")
    with tempfile.TemporaryDirectory() as tmp:
        for set_name, name, vertices, root, lying in _objects(args.egad, Path(tmp)):
            frame = _frame(set_name, name, vertices, root, lying, rng)
            runs = [segment_object(frame.depth, frame.K, frame.X_WC, frame.rgb, config)
                    for _ in range(args.repeat)]
            valid = valid_depth(frame.depth, config.depth_range)
            precision, recall = label_precision_recall(runs[0].pixel_mask, frame.label,
                                                       frame.object_label, valid)
            medians = {p: statistics.median(r.timings[p] for r in runs) for p in PHASES}
            for phase in PHASES:
                totals[phase].append(medians[phase])
            print(f"{name:22s} {precision:7.4f} {recall:7.4f} {len(runs[0].points_W):7d} "
                  + " ".join(f"{1e3 * medians[p]:8.1f}" for p in PHASES))
    print(f"{'median over objects':38s} {' ' * 7}"
          + " ".join(f"{1e3 * statistics.median(totals[p]):8.1f}" for p in PHASES))


if __name__ == "__main__":
    sys.exit(run_app(main))
