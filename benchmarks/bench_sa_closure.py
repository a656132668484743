"""Benchmark (not a test): why the SA baseline's kept grasps are often not force closure.

    .venv/bin/python benchmarks/bench_sa_closure.py [--objects 011_banana,006_mustard_bottle]
        [--seed 0]

Per object, for the 20 grasps one full-schedule run keeps: how many its own energy scores as
force closure (GraspIt!'s 3-D force space on the virtual contacts, energy < 0); how many are
force closure in that same force-only space with the contacts close-hand actually makes
(friction pyramids at mu, 8 edges); and how many are 6-D force closure after close-hand (the
project's epsilon), besides the close-hand successes and contacts per grasp. A drop from the
first count to the second is the virtual contacts' fault; from the second to the third, the
missing torques. Needs `make objects`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from planner.annealing import AnnealingConfig, plan_grasps_sa
from planner.annealing_energy import force_epsilon
from planner.hand import PlannerHand
from planner.objects import load_object
from planner.quality import tangent_basis
from trial.cli import run_app, summary


def _force_space_closure(contacts, mu: float, edges: int = 8) -> bool:
    if len(contacts.points) == 0:
        return False
    inward = -contacts.normals
    t1, t2 = tangent_basis(inward, contacts.tangent_ref)
    a = 2 * np.pi * np.arange(edges) / edges
    forces = (inward[:, None, :] + mu * (np.cos(a)[None, :, None] * t1[:, None, :]
                                         + np.sin(a)[None, :, None] * t2[:, None, :]))
    return force_epsilon(forces.reshape(-1, 3)) > 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=summary(__doc__))
    ap.add_argument("--objects", default="011_banana,006_mustard_bottle")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--objects-root", type=Path, default=Path("data/objects"),
                    help="the object sets (made by `make objects`)")
    args = ap.parse_args(argv)
    hand = PlannerHand()
    config = AnnealingConfig(seed=args.seed)
    mu = config.evaluation.quality.mu
    for name in args.objects.split(","):
        result = plan_grasps_sa(hand, load_object(name, args.objects_root).info, config)
        ev = result.evaluation
        annealed = int(np.sum(result.energies < 0))
        closed_force = sum(_force_space_closure(c, mu) for c in ev.contacts)
        print(f"{name:22s} kept {len(result.energies)}: force space on virtual contacts "
              f"{annealed}, force space on close-hand's contacts {closed_force}, 6-D after "
              f"close-hand {int(ev.force_closure.sum())}; close-hand ok "
              f"{int(ev.close.success.sum())}, contacts per grasp median "
              f"{np.median([len(c.points) for c in ev.contacts]):.0f}", flush=True)


if __name__ == "__main__":
    sys.exit(run_app(main))
