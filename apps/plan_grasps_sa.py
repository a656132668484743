"""GraspIt!-style simulated-annealing grasp planner (the baseline), then close-hand + evaluation.

    .venv/bin/python apps/plan_grasps_sa.py --object 006_mustard_bottle --iterations 40000 \
        --seed 0 --out results/sa_mustard.json
    .venv/bin/python apps/plan_grasps_sa.py --object my_part.stl --scale 0.001 --out g.json

``--iterations`` is the annealing effort, as everywhere in the project: GraspIt!'s full schedule
is 40 000 iterations, its step counter running from 30 000 to 70 000 (the output's metadata
records both). Exit status 0 done, 1 no force-closure grasp found, 2 bad input.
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
from planner.annealing import AnnealingConfig, plan_grasps_sa
from planner.evaluate_io import annotated_grasps
from planner.grasp_io import Grasp, GraspSet, save_grasps
from planner.hand import PlannerHand
from planner.objects import load_object
from trial import inputs
from trial.cli import run_app, summary


def _main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--object", required=True, help="object-set name or mesh file")
    p.add_argument("--iterations", type=int, default=AnnealingConfig().iterations,
                   help="annealing iterations per chain (default: GraspIt!'s full schedule, "
                        "40000; its step counter runs from 30000)")
    p.add_argument("--chains", type=int, default=AnnealingConfig().chains)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, type=Path, help="grasp JSON to write")
    p.add_argument("--objects-root", type=Path, default=DEFAULT_OUTPUT_ROOT)
    p.add_argument("--repair", action="store_true", help="repair a non-watertight mesh")
    p.add_argument("--scale", type=float, default=1.0,
                   help="with a mesh file: factor to metres (0.001 for millimetres)")
    p.add_argument("--mu", type=float, default=PAD_FRICTION,
                   help=f"hand-object friction of the energy and evaluation (default "
                        f"{PAD_FRICTION}, the cell's)")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    inputs.check_number("--iterations", args.iterations, 1, integer=True)
    inputs.check_number("--chains", args.chains, 1, integer=True)
    inputs.check_number("--mu", args.mu, 0, exclusive_minimum=True)
    inputs.check_number("--scale", args.scale, 0, exclusive_minimum=True)
    inputs.check_output("--out", args.out)
    start = time.perf_counter()
    obj = load_object(args.object, args.objects_root, repair=args.repair, scale=args.scale)
    config = AnnealingConfig(chains=args.chains, seed=args.seed).with_iterations(
        args.iterations).with_friction(args.mu)
    hand = PlannerHand()
    result = plan_grasps_sa(hand, obj.info, config, progress=_progress(config))
    elapsed = time.perf_counter() - start
    grasps = GraspSet([Grasp(X, q) for X, q in zip(result.X_OH, result.q_pregrasp, strict=True)],
                      {"name": obj.name, "mesh": str(obj.mesh_path)}, "sa",
                      {"seed": args.seed, "iterations": config.iterations,
                       "step_counter": [config.k0, config.steps], "chains": args.chains,
                       "status": result.status,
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
        print(f"\riteration {done}/{total}  best energy {best_energy:9.4f}  "
              f"{rate:6.0f} iterations/s  eta {eta:5.0f} s", end="", flush=True)

    return report


def main(argv=None) -> int:
    """The program: its exit status (0 done, 2 bad input: see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
