"""Benchmark (not a test): planning time of the trial's arm motion, with and without the
kinematic reachability screen.

    .venv/bin/python benchmarks/bench_planning.py [--sets ycb,egad] [--split test] [--limit 10]
        [--poses 2] [--grasps 550]

Per object of the split and seeded upright pose on the table (the trial's placement), the
true mesh at the true pose (perception's error left out), candidates sampled along surface
normals, closed, scored and ranked as the trial does (table filter included), then the whole
motion planned twice from the ready configuration: with the screen (default) and without it.
Prints per unit the planning wall time (planning model included), the attempts and the chosen
rank, and the median / p90 of both runs and their ratio. Needs `make objects`.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from motion import GraspCandidate, MotionPlanConfig, PlanningModel, plan_grasp_motion
from objects import load_manifest
from perception.plane import Plane
from planner.evaluate import EvaluationConfig
from planner.hand import PlannerHand
from planner.sampling import surface_approach_grasps
from station.scenario import load_scenario
from station.scene_object import object_pose
from trial.cli import require_results, run_app, summary
from trial.evaluation import evaluate_candidates, object_info
from trial.grasp_sources.base import CandidateSet
from trial.perception_stage import true_object_mesh
from trial.setup import ObjectChoice, place_object


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=summary(__doc__))
    ap.add_argument("--sets", default="ycb,egad")
    ap.add_argument("--split", default="test")
    ap.add_argument("--limit", type=int, default=10, help="objects (listed order, all sets)")
    ap.add_argument("--poses", type=int, default=2)
    ap.add_argument("--grasps", type=int, default=550)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--objects-root", type=Path, default=Path("data/objects"))
    args = ap.parse_args(argv)
    sets = args.sets.split(",")
    records = [r for r in load_manifest(args.objects_root)
               if r.set_name in sets and r.split == args.split][:args.limit]
    base = load_scenario("default")
    hand = PlannerHand()
    times: dict[str, list[float]] = {"screen": [], "no screen": []}
    found = {"screen": 0, "no screen": 0}
    for record in records:
        for k in range(args.poses):
            rng = np.random.default_rng(args.seed + k)
            choice = ObjectChoice(record.set_name, record.name, record.split)
            scenario = place_object(base, choice, rng)
            mesh = true_object_mesh(scenario.object)
            X_WO = object_pose(scenario.object)
            X, q = surface_approach_grasps(mesh, args.grasps, rng)
            plane = Plane(np.array([0.0, 0.0, 1.0]), -scenario.object.table_z)
            ranked = evaluate_candidates(hand, object_info(mesh), CandidateSet(True, "ok", X, q),
                                         X_WO.GetAsMatrix4(), plane,
                                         config=EvaluationConfig(close_hand=True))
            cands = [GraspCandidate(X[i], q[i], ranked.q_grasp[i]) for i in range(len(X))]
            line = [f"{record.name:28s} pose {k}:"]
            for label, screen in (("screen", True), ("no screen", False)):
                start = time.perf_counter()
                model = PlanningModel.for_scenario(scenario, mesh, X_WO)
                plan = plan_grasp_motion(model, model.q_ready, X_WO, cands, ranked.order,
                                         dataclasses.replace(MotionPlanConfig(), screen=screen))
                wall = time.perf_counter() - start
                times[label].append(wall)
                found[label] += plan.success
                rank = (list(ranked.order).index(plan.chosen_index) if plan.success else None)
                line.append(f"{label} {wall:6.2f} s, {len(plan.attempts):2d} attempts, "
                            f"rank {rank};")
            print(" ".join(line), flush=True)
    require_results("bench_planning", times)
    for label, values in times.items():
        v = np.array(values)
        print(f"{label:9s}: median {np.median(v):.2f} s, p90 {np.percentile(v, 90):.2f} s, "
              f"planned {found[label]}/{len(v)}")
    ratio = [b / a for a, b in zip(times["screen"], times["no screen"], strict=True)]
    print(f"no screen / screen, median per unit: {statistics.median(ratio):.1f}x")


if __name__ == "__main__":
    sys.exit(run_app(main))
