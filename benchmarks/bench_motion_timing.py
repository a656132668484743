"""Benchmark (not a test): time parameterisation of random Panda joint paths.

Usage (from the repository root):
    .venv/bin/python benchmarks/bench_motion_timing.py [--paths 100] [--seed 0]

Prints, per path family (random start/goal pairs, random 3-6 waypoint polylines, smooth paths
through 50 dense waypoints), the median and 95th percentile wall time [ms] of
``time_joint_path`` (TOPPRA, smoothing, 1 kHz sampling and verification), the median duration
of the motion [s], attempts and the worst 1 kHz limit ratios; then the duration of a 1 rad move
of joint 1 from the ready pose and the cost of sampling a trajectory at 1 kHz.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from cell.panda import PANDA_READY_Q
from motion.limits import FrankaLimits, check_command_stream
from motion.timing import time_joint_path
from trial.cli import require_results, run_app, summary


def _families(rng: np.random.Generator, n: int, limits: FrankaLimits):
    span = limits.q_max - limits.q_min
    pairs = [limits.q_min + rng.random((2, 7)) * span for _ in range(n)]
    polylines = [limits.q_min + rng.random((rng.integers(3, 7), 7)) * span for _ in range(n)]
    lam = np.linspace(0.0, 1.0, 50)[:, None]
    centre = (limits.q_min + limits.q_max) / 2
    smooth = []
    for _ in range(n):
        c = rng.uniform(-0.5, 0.5, (3, 7))
        smooth.append(centre + lam * c[0] + np.sin(np.pi * lam) * c[1]
                      + 0.2 * np.sin(3 * np.pi * lam) * c[2])
    return {"pairs": (pairs, "polyline"), "polylines": (polylines, "polyline"),
            "smooth": (smooth, "smooth")}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument("--paths", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    limits = FrankaLimits.panda()
    rng = np.random.default_rng(args.seed)
    time_joint_path(np.array([PANDA_READY_Q, np.add(PANDA_READY_Q, 0.1)]))  # warm-up
    for name, (paths, kind) in _families(rng, args.paths, limits).items():
        walls, durations, attempts, worst = [], [], [], np.zeros(4)
        for W in paths:
            result = time_joint_path(W, kind=kind)
            if not result.success:
                print(f"  {name}: failure {result.status}: {result.message}")
                continue
            walls.append(1e3 * result.wall_time)
            durations.append(result.trajectory.duration)
            attempts.append(result.attempts)
            worst = np.maximum(worst, list(result.check.ratios.values()))
        require_results(f"bench_motion_timing: {name}", walls)
        print(f"{name:10s} ({kind}): {len(walls)}/{len(paths)} ok, wall median "
              f"{statistics.median(walls):.1f} ms, p95 {np.percentile(walls, 95):.1f}"
              f" ms; duration median {statistics.median(durations):.2f} s; max attempts "
              f"{max(attempts)}; worst ratios q/v/a/j {np.round(worst, 3).tolist()}")
    ready = np.array(PANDA_READY_Q)
    result = time_joint_path(np.array([ready, ready + np.eye(7)[0]]))
    trajectory = result.trajectory
    start = time.perf_counter()
    t, Q = trajectory.sample()
    sampled = time.perf_counter() - start
    start = time.perf_counter()
    check_command_stream(t, Q, limits)
    checked = time.perf_counter() - start
    print(f"1 rad move of joint 1: duration {trajectory.duration:.4f} s, timing "
          f"{1e3 * result.wall_time:.1f} ms; sampling {len(t)} samples {1e3 * sampled:.2f} ms, "
          f"check {1e3 * checked:.2f} ms")


if __name__ == "__main__":
    sys.exit(run_app(main))
