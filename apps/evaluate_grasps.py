"""Evaluate grasps on an object: contacts, epsilon, hull volume, interpenetration, force closure.

    .venv/bin/python apps/evaluate_grasps.py --object 003_cracker_box --grasps in.json \
        --out out.json [--close-hand] [--mu 0.5]

The grasp file must be for this object (its recorded name, and palms within reach of the mesh;
``--any-object`` skips the name check). Exit status 0 done, 2 bad input.
"""

from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from cell.barrett import PAD_FRICTION
from objects import DEFAULT_OUTPUT_ROOT
from planner.evaluate import EvaluationConfig, evaluate_grasps
from planner.evaluate_io import annotated_grasps
from planner.grasp_io import save_grasps
from planner.hand import PlannerHand
from planner.objects import analysed, read_object
from planner.quality import QualityConfig
from trial import inputs
from trial.cli import run_app, summary


def _main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--object", required=True, help="object-set name or mesh file")
    p.add_argument("--grasps", required=True, type=Path, help="input grasp JSON")
    p.add_argument("--out", required=True, type=Path, help="output grasp JSON with scores")
    p.add_argument("--close-hand", action="store_true", help="close the fingers first")
    p.add_argument("--mu", type=float, default=PAD_FRICTION,
                   help=f"friction coefficient (default {PAD_FRICTION}, the cell's)")
    p.add_argument("--volume", action="store_true",
                   help="also compute the grasp wrench space volume (builds the whole hull, "
                        "slower; otherwise the output's volume is null)")
    p.add_argument("--objects-root", type=Path, default=DEFAULT_OUTPUT_ROOT)
    p.add_argument("--repair", action="store_true", help="repair a non-watertight mesh")
    p.add_argument("--scale", type=float, default=1.0,
                   help="with a mesh file: factor to metres (0.001 for millimetres)")
    p.add_argument("--any-object", action="store_true",
                   help="evaluate even when the grasp file names another object")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    inputs.check_number("--mu", args.mu, 0, exclusive_minimum=True)
    inputs.check_number("--scale", args.scale, 0, exclusive_minimum=True)
    inputs.check_output("--out", args.out)
    grasps = inputs.check_grasp_file(args.grasps)
    name, path, mesh = read_object(args.object, args.objects_root, repair=args.repair,
                                   scale=args.scale)
    inputs.check_grasps_match(grasps, name, mesh, args.any_object)  # before the costly grid
    obj = analysed(name, path, mesh)
    config = EvaluationConfig(close_hand=args.close_hand,
                              quality=replace(QualityConfig(), mu=args.mu, volume=args.volume))
    hand = PlannerHand()
    X, q = grasps.arrays()
    ev = evaluate_grasps(hand, obj.info, X, q, config)
    out = annotated_grasps(grasps, ev, hand.link_names, config)
    out.object.setdefault("name", obj.name)
    out.object.setdefault("mesh", str(obj.mesh_path))
    save_grasps(args.out, out)
    eps = ev.epsilon
    print(f"{len(q)} grasps on {obj.name}: {int(ev.force_closure.sum())} force closure, "
          f"epsilon max {eps.max(initial=0):.3f}, median "
          f"{np.median(eps) if len(eps) else 0:.3f}; interpenetration median "
          f"{np.median(ev.interpenetration_cm3) if len(eps) else 0:.3f} cm^3")
    print("time [s]: " + ", ".join(f"{k} {v:.3f}" for k, v in ev.timings.items()))
    print(f"wrote {args.out}")
    return 0


def main(argv=None) -> int:
    """The program: its exit status (0 done, 2 bad input: see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
