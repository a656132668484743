"""Benchmark (not a test): the simulated station.

Usage (from the repository root):
    .venv/bin/python benchmarks/bench_station.py [--object cylinder_r3_h15] [--scenario default]
        [--set ycb --object 013_apple] [--objects-root data/objects]

Prints the wall time to build the station (median of 3) and the real-time factor (simulated /
wall time) of the close-lift-rotate sequence with the scenario's camera (it renders when read,
so a sequence that reads no image costs no rendering) and without cameras. With ``--builds N``
also the memory of N stations built, simulated briefly and rendered one after the other in
this process, closed (``StationSimulation.close``) and, in the same run, left to Python's
garbage collector as before: the resident memory after each build and the growth per build.
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import sys
import time
from pathlib import Path

from motion import PlanningModel
from motion.setup import pose_hand_over_object
from station.scenario import load_scenario
from station.twin.builder import MakeStation
from station.twin.runner import StationSimulation
from trial.cli import run_app, summary
from trial.sequences import close_lift_rotate


def _sequence_rtf(scenario) -> tuple[float, float, str]:
    with StationSimulation(scenario) as sim:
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
    parser.add_argument("--builds", type=int, default=0,
                        help="also measure memory over this many stations, closed and not")
    args = parser.parse_args(argv)
    if args.builds < 0:
        parser.error(f"--builds must be >= 0, got {args.builds}")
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
    if args.builds:
        for close in (True, False):  # closed first: the leak of the second adds to its RSS
            rss = _memory_series(scenario, args.builds, close)
            per_build = (rss[-1] - rss[0]) / max(len(rss) - 1, 1)
            print(f"{args.builds} stations, {'closed' if close else 'not closed (before)'}: "
                  f"RSS {rss[0]:.0f} -> {rss[-1]:.0f} MiB, {per_build:+.2f} MiB per build; "
                  "after each: " + " ".join(f"{r:.0f}" for r in rss))


def _rss_mib() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _memory_series(scenario, builds: int, close: bool) -> list[float]:
    """Resident memory [MiB] after each of ``builds`` stations (built, 10 ms simulated, one
    frame read when the scenario has a camera)."""
    import gc

    rss = []
    for _ in range(builds):
        sim = StationSimulation(scenario)
        sim.advance(0.01)
        for name in scenario.cameras:
            sim.read(f"{name}.depth_image_32f")
        if close:
            sim.close()
        del sim
        gc.collect()
        rss.append(_rss_mib())
    return rss


if __name__ == "__main__":
    sys.exit(run_app(main))
