"""Benchmark (not a test): shape completion on held-out (test-split) YCB and EGAD-like objects.

Usage (from the repository root, needs ``data/objects`` from ``apps/make_objects.py``):
    .venv/bin/python benchmarks/bench_completion.py [--views 3] [--seed 0] \
        [--checkpoint models/checkpoints/shape_completion.pt] [--threshold 0.5]

For each test-split object, ``--views`` synthetic partial views (random pose, 45 deg camera,
random azimuth; see ``models/shape_completion/views.py``) are completed by the network and
by the two baselines (convex hull; mirror about the view-normal plane + hull), every result
clipped to the view's table. Sets: YCB and EGAD-like test objects, the test primitives, and
``--procedural N`` held-out procedural shapes (boxes, plates, blocks, frusta, capsules, cups,
bowls from seed ``--procedural-seed``, which no training or validation data uses). Prints per
set and per family (YCB family, primitive shape, procedural kind; ``boxes`` pools the
box-shaped ones) the mean Chamfer [mm] and voxel IoU per method, which method wins both, and
the median time per object; writes ``results/completion_benchmark.json``.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np
import torch
import trimesh

from models.shape_completion import (
    DEFAULT_CHECKPOINT,
    METHODS,
    VoxelShapeCompleter,
    score_view,
    summarize,
)
from models.shape_completion.shapes import SHAPE_KINDS, procedural_shape
from objects import load_manifest
from trial.cli import require_results, run_app
from trial.cli import summary as app_summary

BOX_FAMILIES = ("box", "plate", "l_block", "t_block", "rect_frustum", "026", "010", "food_boxes",
                "cubes", "036", "061")
"""Families counted as box-shaped (flat faces, sharp edges)."""

_log = logging.getLogger("bench_completion")


def _forward_ms(completer: VoxelShapeCompleter, repeat: int = 20) -> float:
    r = completer.config.grid.resolution
    grid = np.zeros((r, r, r), bool)
    grid[15:25, 15:25, 10:15] = True
    completer.predict(grid)
    start = time.perf_counter()
    for _ in range(repeat):
        completer.predict(grid)
    return 1e3 * (time.perf_counter() - start) / repeat


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=app_summary(__doc__))
    parser.add_argument("--objects-root", type=Path, default=Path("data/objects"),
                        help="the object sets whose test split is scored (`make objects`)")
    parser.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument("--views", type=int, default=3)
    parser.add_argument("--threshold", type=float, default=0.5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--procedural", type=int, default=36,
                        help="held-out procedural shapes (0: none)")
    parser.add_argument("--procedural-seed", type=int, default=3000)
    parser.add_argument("--out", type=Path, default=Path("results/completion_benchmark.json"))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    completer = VoxelShapeCompleter.from_checkpoint(args.checkpoint, threshold=args.threshold)
    report = {"checkpoint": str(args.checkpoint), "threads": torch.get_num_threads(),
              "forward_ms_mean": _forward_ms(completer), "sets": {}}
    groups: dict[str, list[tuple[str, str, trimesh.Trimesh]]] = {}
    for record in load_manifest(args.objects_root):
        if record.split == "test":
            groups.setdefault(record.set_name, []).append(
                (record.name, record.family, trimesh.load(record.obj_path, force="mesh")))
    groups["procedural"] = [(f"{kind}_{k // len(SHAPE_KINDS)}", kind,
                             procedural_shape(kind, args.procedural_seed, k // len(SHAPE_KINDS)))
                            for k in range(args.procedural)
                            for kind in (SHAPE_KINDS[k % len(SHAPE_KINDS)],)]
    boxes = []
    for set_name, objects in groups.items():
        rng, by_family = np.random.default_rng(args.seed), {}
        for name, family, mesh in objects:
            for _ in range(args.views):
                score = score_view(completer, name, mesh, rng)
                if score is not None:
                    by_family.setdefault(family, []).append(score)
        scores = [s for family in by_family.values() for s in family]
        if not scores:
            _log.warning("%s: no view of its %d objects was scored; left out", set_name,
                         len(objects))
            continue
        boxes += [s for f, family in by_family.items() if f in BOX_FAMILIES for s in family]
        report["sets"][set_name] = summary = _summary(scores)
        summary["objects"] = len(objects)
        summary["families"] = {f: _summary(v) for f, v in sorted(by_family.items())}
        _log.info("%s: %d objects, %d views", set_name, len(objects), len(scores))
        _print(summary, "  ")
        for family, fam in summary["families"].items():
            _log.info("  family %s (%d views): %s", family, fam["timing_ms"]["n_views"],
                      ", ".join(f"{m} {fam[m]['chamfer_mm']:.2f} mm / {fam[m]['iou']:.3f}"
                                for m in METHODS))
    if boxes:
        report["sets"]["boxes (pooled)"] = _summary(boxes)
        _log.info("box-shaped families pooled (%d views):", len(boxes))
        _print(report["sets"]["boxes (pooled)"], "  ")
    _log.info("forward pass alone: %.1f ms (mean of 20)", report["forward_ms_mean"])
    require_results("bench_completion", report["sets"])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1))


def _summary(scores) -> dict:
    summary = summarize(scores)
    best_chamfer = min(METHODS, key=lambda m: summary[m]["chamfer_mm"])
    best_iou = max(METHODS, key=lambda m: summary[m]["iou"])
    summary["best_chamfer"], summary["best_iou"] = best_chamfer, best_iou
    return summary


def _print(summary: dict, indent: str) -> None:
    for method in METHODS:
        _log.info("%s%-12s Chamfer %6.2f mm  IoU %.3f", indent, method,
                  summary[method]["chamfer_mm"], summary[method]["iou"])
    _log.info("%sbest: Chamfer %s, IoU %s; time per object: network %.1f ms, with meshing "
              "%.1f ms (median)", indent, summary["best_chamfer"], summary["best_iou"],
              summary["timing_ms"]["network_median"], summary["timing_ms"]["with_meshing_median"])


if __name__ == "__main__":
    sys.exit(run_app(main))
