"""Benchmark (not a test): epsilon throughput and the cost of evaluating many grasps.

    .venv/bin/python benchmarks/bench_grasp_evaluation.py
        [--objects 006_mustard_bottle,005_tomato_soup_can,011_banana] [--grasps 550] [--repeats 5]

Needs the object sets (`make objects`) for named objects, or pass mesh paths. Prints epsilon
evaluations per second for 3, 5, 7 and 12 contacts (8-edge pyramids) by the default inner-hull
method and by the full-hull reference, and per object the median over the repeats of each stage
of close-hand + contacts + epsilon + interpenetration on N sampled grasps, with the contact
counts and the force-closure rate. Each stage runs on the whole batch; epsilon uses both cores.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from planner.evaluate import EvaluationConfig, evaluate_grasps
from planner.hand import PlannerHand
from planner.objects import load_object
from planner.quality import QualityConfig, epsilon_quality
from planner.sampling import surface_approach_grasps
from trial.cli import require_results, run_app, summary


def epsilon_rate(n_contacts: int, trials: int, rng: np.random.Generator, method: str
                 ) -> tuple[float, float]:
    """Evaluations per second and the force-closure fraction on random sphere contact sets."""
    sets = []
    for _ in range(trials):
        d = rng.normal(size=(n_contacts, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        sets.append((0.05 * d, -d))
    config = QualityConfig(method=method)
    start = time.perf_counter()
    fc = sum(epsilon_quality(p, n, np.zeros(3), 0.05, config).force_closure for p, n in sets)
    return trials / (time.perf_counter() - start), fc / trials


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=summary(__doc__))
    ap.add_argument("--objects", default="006_mustard_bottle,005_tomato_soup_can,011_banana")
    ap.add_argument("--grasps", type=int, default=550)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--objects-root", type=Path, default=Path("data/objects"),
                    help="the object sets (made by `make objects`)")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    for n in (3, 5, 7, 12):
        fast, fc = epsilon_rate(n, 100, rng, "inner")
        ref, _ = epsilon_rate(n, 30 if n > 7 else 100, rng, "hull")
        print(f"epsilon, {n:2d} contacts: inner {fast:6.0f}/s, reference hull {ref:6.0f}/s "
              f"(force closure {fc:.0%})")
    hand = PlannerHand()
    totals = []
    for name in args.objects.split(","):
        t = time.perf_counter()
        obj = load_object(name, args.objects_root)
        print(f"object {obj.name}: SDF grid {obj.info.sdf.values.shape} built in "
              f"{time.perf_counter() - t:.2f} s (once per object, not counted below)")
        X, q = surface_approach_grasps(obj.mesh, args.grasps, rng)
        config = EvaluationConfig(close_hand=True)
        runs = [evaluate_grasps(hand, obj.info, X, q, config) for _ in range(args.repeats)]
        for stage in runs[0].timings:
            values = [r.timings[stage] for r in runs]
            print(f"  {args.grasps} grasps, {stage:17s} median {statistics.median(values):7.3f} s")
        totals.append(statistics.median(r.timings["total"] for r in runs))
        ev = runs[-1]
        counts = np.array([len(c.link) for c in ev.contacts])
        top = np.sort(ev.epsilon)[::-1][:10]
        print(f"  contacts per grasp median {np.median(counts):.0f} (max {counts.max()}), force "
              f"closure {ev.force_closure.mean():.0%}, close-hand ok {ev.close.success.mean():.0%}"
              f", top-10 epsilon mean {top.mean():.3f}")
    require_results("bench_grasp_evaluation", totals)
    print(f"total per {args.grasps} grasps, median over objects: {statistics.median(totals):.3f} s")


if __name__ == "__main__":
    sys.exit(run_app(main))
