"""Benchmark (not a test): shape completion on held-out (test-split) YCB and EGAD-like objects.

Usage (from the repository root, needs ``data/objects`` from ``apps/make_objects.py``):
    .venv/bin/python benchmarks/bench_completion.py [--views 3] [--seed 0] \
        [--checkpoint models/checkpoints/shape_completion.pt] [--threshold 0.5]

For each test-split object, ``--views`` synthetic partial views (random pose, 45 deg camera,
random azimuth; see ``models/shape_completion/views.py``) are completed by the network and
by the two baselines (convex hull; mirror about the view-normal plane + hull). Prints per set
the mean Chamfer [mm] and voxel IoU per method and the median time per object (network
forward; voxelise + forward + meshing), and writes ``results/completion_benchmark.json``.
"""

from __future__ import annotations

import argparse
import json
import logging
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
from objects import load_manifest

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=Path, default=Path("data/objects"))
    parser.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument("--views", type=int, default=3)
    parser.add_argument("--threshold", type=float, default=0.5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("results/completion_benchmark.json"))
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    completer = VoxelShapeCompleter.from_checkpoint(args.checkpoint, threshold=args.threshold)
    report = {"checkpoint": str(args.checkpoint), "threads": torch.get_num_threads(),
              "forward_ms_mean": _forward_ms(completer), "sets": {}}
    for set_name in ("ycb", "egad"):
        records = [r for r in load_manifest(args.objects)
                   if r.split == "test" and r.set_name == set_name]
        rng, scores = np.random.default_rng(args.seed), []
        for record in records:
            mesh = trimesh.load(record.obj_path, force="mesh")
            for _ in range(args.views):
                score = score_view(completer, record.name, mesh, rng)
                if score is not None:
                    scores.append(score)
        report["sets"][set_name] = summary = summarize(scores)
        summary["objects"] = len(records)
        _log.info("%s: %d objects, %d views", set_name, len(records), len(scores))
        for method in METHODS:
            _log.info("  %-12s Chamfer %6.2f mm  IoU %.3f", method,
                      summary[method]["chamfer_mm"], summary[method]["iou"])
        _log.info("  time per object: network %.1f ms, with meshing %.1f ms (median)",
                  summary["timing_ms"]["network_median"],
                  summary["timing_ms"]["with_meshing_median"])
    _log.info("forward pass alone: %.1f ms (mean of 20)", report["forward_ms_mean"])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
