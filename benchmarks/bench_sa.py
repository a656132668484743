"""Benchmark (not a test): the simulated-annealing baseline on several objects.

    .venv/bin/python benchmarks/bench_sa.py [--objects 003_cracker_box,...] [--iterations 40000]
        [--out results/bench_sa.json]

Per object: wall time of the planner (annealing + close-hand + evaluation of the kept grasps)
and the epsilon of its top-10 grasps after close-hand. Needs the object sets (`make objects`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from planner.annealing import AnnealingConfig, plan_grasps_sa
from planner.hand import PlannerHand
from planner.objects import load_object
from trial.cli import require_results, run_app, summary

DEFAULT_OBJECTS = "003_cracker_box,005_tomato_soup_can,006_mustard_bottle,011_banana,025_mug"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=summary(__doc__))
    ap.add_argument("--objects", default=DEFAULT_OBJECTS)
    ap.add_argument("--iterations", type=int, default=AnnealingConfig().iterations,
                    help="annealing iterations per chain (GraspIt!'s full schedule: 40000, "
                         "its step counter from 30000)")
    ap.add_argument("--chains", type=int, default=AnnealingConfig().chains)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("results/bench_sa.json"))
    ap.add_argument("--objects-root", type=Path, default=Path("data/objects"),
                    help="the object sets (made by `make objects`)")
    args = ap.parse_args(argv)
    hand = PlannerHand()
    rows = []
    for name in args.objects.split(","):
        obj = load_object(name, args.objects_root)
        config = AnnealingConfig(chains=args.chains, seed=args.seed).with_iterations(
            args.iterations)
        start = time.perf_counter()
        result = plan_grasps_sa(hand, obj.info, config)
        wall = time.perf_counter() - start
        eps = np.sort(result.evaluation.epsilon)[::-1]
        rows.append({"object": name, "wall_s": wall, "iterations": result.iterations,
                     "chains": args.chains, "kept": len(eps),
                     "force_closure": int(result.force_closure.sum()),
                     "top10_epsilon_mean": float(eps[:10].mean()) if len(eps) else 0.0,
                     "top10_epsilon": eps[:10].tolist(), "status": result.status,
                     "interpenetration_cm3_top10_median": float(np.median(
                         result.evaluation.interpenetration_cm3[np.argsort(
                             -result.evaluation.epsilon)[:10]])) if len(eps) else 0.0})
        r = rows[-1]
        print(f"{name:22s} {wall:7.1f} s  force closure {r['force_closure']:2d}/{r['kept']}  "
              f"top-10 epsilon mean {r['top10_epsilon_mean']:.3f}  ({result.status})", flush=True)
    require_results("bench_sa", rows)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=1))
    walls = [r["wall_s"] for r in rows]
    print(f"median wall time {np.median(walls):.1f} s over {len(rows)} objects; wrote {args.out}")


if __name__ == "__main__":
    sys.exit(run_app(main))
