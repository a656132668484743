"""Benchmark (not a test): the simulated station.

Usage (from the repository root):
    .venv/bin/python benchmarks/bench_station.py [--object cylinder_r3_h15] [--scenario default]
        [--set ycb --object 013_apple] [--objects-root data/objects]

Prints the wall time to build the station (median of 3) and the real-time factor (simulated /
wall time) of the close-lift-rotate sequence with the scenario's camera (it renders when read,
so a sequence that reads no image costs no rendering) and without cameras.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import sys
import time
from pathlib import Path

from planner.motion import PlanningModel
from planner.motion.setup import pose_hand_over_object
from station.builder import MakeStation
from station.runner import StationSimulation
from station.scenario import load_scenario
from trial.cli import run_app, summary
from trial.sequences import close_lift_rotate


def _sequence_rtf(scenario) -> tuple[float, float, str]:
    sim = StationSimulation(scenario)
    model = PlanningModel.for_scenario(scenario)
    if not pose_hand_over_object(sim, scenario, model=model).success:
        raise SystemExit("IK failed for the pre-grasp pose")
    sim.advance(0.05)
    result = close_lift_rotate(sim, model)
    return result.sim_time / result.wall_time, result.sim_time, result.status


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument("--scenario", default="default")
    parser.add_argument("--object", default="cylinder_r3_h15")
    parser.add_argument("--set", default="primitives", help="primitives, ycb or egad")
    parser.add_argument("--objects-root", default=None, help="object-set root (ycb, egad)")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    scenario.object.name, scenario.object.set = args.object, args.set
    if args.objects_root:
        scenario.object.root = str(Path(args.objects_root).resolve())
    builds = []
    for _ in range(3):
        start = time.perf_counter()
        MakeStation(scenario)
        builds.append(time.perf_counter() - start)
    print(f"build station ({args.scenario}): {statistics.median(builds):.3f} s (median of 3)")
    with_camera = _sequence_rtf(scenario)
    no_camera = copy.deepcopy(scenario)
    no_camera.cameras = {}
    without = _sequence_rtf(no_camera)
    for label, (rtf, sim_time, status) in (("with camera", with_camera),
                                           ("no camera", without)):
        print(f"close-lift-rotate, {label}: real-time factor {rtf:.2f} "
              f"({sim_time:.1f} s simulated, {status})")


if __name__ == "__main__":
    sys.exit(run_app(main))
