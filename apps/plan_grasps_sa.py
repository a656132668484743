"""GraspIt!-style simulated-annealing grasp planner (the baseline), then close-hand + evaluation.

    .venv/bin/python apps/plan_grasps_sa.py --object 006_mustard_bottle --steps 70000 --seed 0 \
        --out results/sa_mustard.json
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from cell.barrett import PAD_FRICTION
from objects import DEFAULT_OUTPUT_ROOT
from objects.errors import ObjectsError
from planner.annealing import AnnealingConfig, plan_grasps_sa
from planner.errors import PlannerError
from planner.evaluate_io import annotated_grasps
from planner.grasp_io import Grasp, GraspSet, save_grasps
from planner.hand import PlannerHand
from planner.objects import load_object


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--object", required=True, help="object-set name or mesh file")
    p.add_argument("--steps", type=int, default=70_000, help="last step (counted from --k0)")
    p.add_argument("--k0", type=int, default=30_000, help="first step counter value")
    p.add_argument("--chains", type=int, default=AnnealingConfig().chains)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, type=Path, help="grasp JSON to write")
    p.add_argument("--objects-root", type=Path, default=DEFAULT_OUTPUT_ROOT)
    p.add_argument("--repair", action="store_true", help="repair a non-watertight mesh")
    p.add_argument("--mu", type=float, default=PAD_FRICTION,
                   help=f"hand-object friction of the energy and evaluation (default "
                        f"{PAD_FRICTION}, the cell's)")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    start = time.perf_counter()
    try:
        obj = load_object(args.object, args.objects_root, repair=args.repair)
        config = AnnealingConfig(steps=args.steps, k0=args.k0, chains=args.chains,
                                 seed=args.seed).with_friction(args.mu)
        hand = PlannerHand()
        result = plan_grasps_sa(hand, obj.info, config, progress=_progress(config))
    except (PlannerError, ObjectsError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    elapsed = time.perf_counter() - start
    grasps = GraspSet([Grasp(X, q) for X, q in zip(result.X_OH, result.q_pregrasp, strict=True)],
                      {"name": obj.name, "mesh": str(obj.mesh_path)}, "sa",
                      {"seed": args.seed, "steps": args.steps, "k0": args.k0,
                       "chains": args.chains, "status": result.status,
                       "energies": result.energies.tolist(), "timings_s": result.timings,
                       "wall_time_s": elapsed})
    if result.evaluation is not None:
        grasps = annotated_grasps(grasps, result.evaluation, hand.link_names,
                                  replace(config.evaluation))
    save_grasps(args.out, grasps)
    eps = np.sort(result.evaluation.epsilon)[::-1] if result.evaluation is not None else []
    print(f"\n{obj.name}: {len(result.X_OH)} grasps, {int(np.sum(result.force_closure))} force "
          f"closure after close-hand; top-10 epsilon mean "
          f"{np.mean(eps[:10]) if len(eps) else 0:.3f}; status {result.status}")
    print(f"time {elapsed:.1f} s ({result.iterations} iterations x {args.chains} chains)")
    print(f"wrote {args.out}")
    return 0 if result.success else 1


def _progress(config: AnnealingConfig):
    total = config.steps - config.k0
    start = time.perf_counter()

    def report(step: int, best_energy: float) -> None:
        done = step - config.k0
        rate = done / max(time.perf_counter() - start, 1e-9)
        eta = (total - done) / max(rate, 1e-9)
        print(f"\rstep {step}/{config.steps}  best energy {best_energy:9.4f}  "
              f"{rate:6.0f} steps/s  eta {eta:5.0f} s", end="", flush=True)

    return report


if __name__ == "__main__":
    sys.exit(main())
