"""Benchmark (not a test): Barrett forward kinematics of many grasps × all surface points.

Usage (from the repository root):
    .venv/bin/python benchmarks/bench_hand_kinematics.py [--grasps 1000] [--repeats 50]
        [--threads N] [--device cpu|cuda]

Prints the median wall time [ms] of ``BarrettKinematics.forward`` (float32 and float64, buffers
in the input dtype) and of forward + backward of a scalar loss over all points.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import torch

from models.kinematics import BarrettKinematics
from trial.cli import run_app, summary


def _sync(device: str) -> None:
    if device == "cuda":
        torch.cuda.synchronize()


def _median_ms(fn, repeats: int, device: str) -> float:
    for _ in range(3):
        fn()
    times = []
    for _ in range(repeats):
        _sync(device)
        start = time.perf_counter()
        fn()
        _sync(device)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def _inputs(n: int, dtype: torch.dtype, device: str, grad: bool) -> list[torch.Tensor]:
    gen = torch.Generator().manual_seed(0)
    q = torch.rand(n, 7, generator=gen, dtype=torch.float64) * torch.tensor(
        [3.14, 2.44, 2.44, 2.44, 0.84, 0.84, 0.84], dtype=torch.float64)
    t = torch.rand(n, 3, generator=gen, dtype=torch.float64) - 0.5
    r = torch.randn(n, 3, generator=gen, dtype=torch.float64)
    return [x.to(device, dtype).requires_grad_(grad) for x in (q, t, r)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument("--grasps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    parser.add_argument("--device", default="cpu", choices=("cpu", "cuda"))
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, device {args.device}, threads {torch.get_num_threads()}, "
          f"{args.grasps} grasps, {args.repeats} repeats")
    for dtype in (torch.float32, torch.float64):
        hand = BarrettKinematics.from_sdf().to(args.device, dtype)
        q, t, r = _inputs(args.grasps, dtype, args.device, grad=False)
        with torch.no_grad():
            fwd = _median_ms(lambda h=hand, a=(q, t, r): h(*a), args.repeats, args.device)
        qg, tg, rg = _inputs(args.grasps, dtype, args.device, grad=True)

        def fwd_bwd(h=hand, a=(qg, tg, rg)):
            res = h(*a)
            (res.points.square().sum() + res.normals.sum()).backward()

        both = _median_ms(fwd_bwd, args.repeats, args.device)
        print(f"{str(dtype):14s} points {hand.num_points:5d}  forward {fwd:8.2f} ms  "
              f"forward+backward {both:8.2f} ms  (median)")


if __name__ == "__main__":
    sys.exit(run_app(main))
