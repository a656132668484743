"""Benchmark (not a test): epsilon throughput and the cost of evaluating many grasps.

    .venv/bin/python benchmarks/bench_grasp_evaluation.py [--object 006_mustard_bottle]
        [--grasps 550] [--repeats 3]

Needs the object sets (`make objects`) for a named object, or pass a mesh path. Prints epsilon
evaluations per second for 3, 5 and 7 contacts (8-edge pyramids, exact 6-D hull) and the median
per-stage time of close-hand + contacts + epsilon + interpenetration on N sampled grasps.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from planner.evaluate import EvaluationConfig, evaluate_grasps
from planner.hand import PlannerHand
from planner.objects import load_object
from planner.quality import epsilon_quality
from planner.sampling import surface_approach_grasps


def epsilon_rate(n_contacts: int, trials: int, rng: np.random.Generator) -> tuple[float, float]:
    """Evaluations per second and the force-closure fraction on random sphere contact sets."""
    sets = []
    for _ in range(trials):
        d = rng.normal(size=(n_contacts, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        sets.append((0.05 * d, -d))
    start = time.perf_counter()
    fc = sum(epsilon_quality(p, n, np.zeros(3), 0.05).force_closure for p, n in sets)
    return trials / (time.perf_counter() - start), fc / trials


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--object", default="006_mustard_bottle")
    ap.add_argument("--grasps", type=int, default=550)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    for n in (3, 5, 7):
        rate, fc = epsilon_rate(n, 300, rng)
        print(f"epsilon, {n} contacts: {rate:8.0f} evaluations/s (force closure {fc:.0%})")
    t = time.perf_counter()
    obj = load_object(args.object)
    print(f"object {obj.name}: SDF grid {obj.info.sdf.values.shape} built in "
          f"{time.perf_counter() - t:.2f} s (once per object, not counted below)")
    hand = PlannerHand()
    X, q = surface_approach_grasps(obj.mesh, args.grasps, rng)
    config = EvaluationConfig(close_hand=True)
    runs = [evaluate_grasps(hand, obj.info, X, q, config) for _ in range(args.repeats)]
    for stage in runs[0].timings:
        values = [r.timings[stage] for r in runs]
        print(f"{args.grasps} grasps, {stage:17s} median {statistics.median(values):7.3f} s")
    ev = runs[-1]
    top = np.sort(ev.epsilon)[::-1][:10]
    print(f"force closure {ev.force_closure.mean():.0%}, close-hand ok "
          f"{ev.close.success.mean():.0%}, top-10 epsilon mean {top.mean():.3f}")


if __name__ == "__main__":
    main()
