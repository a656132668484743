"""Benchmark of whole grasp trials on the simulated station (not a test).

Per-stage times (perception, completion, grasp source, evaluation, IK + planning, execution
i.e. simulation), peak memory and the success rate with its Wilson 95% interval over a series
of trials on YCB objects (drawn per trial, seeded random upright poses) with the SA source.

    .venv/bin/python benchmarks/bench_trial.py --trials 20 --sa-steps 10000
    # needs data/objects (make objects); writes results/bench_trial.{json,sqlite}
"""

from __future__ import annotations

import argparse
import json
import logging
import resource
import sys
import time
from pathlib import Path

import numpy as np

from models.shape_completion import VoxelShapeCompleter
from station.scenario import load_scenario
from trial.log import TrialLog
from trial.run import STAGES, TrialConfig
from trial.series import SeriesConfig, run_series
from trial.stats import wilson_interval


def _parse(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--set", default="ycb")
    p.add_argument("--split", default=None)
    p.add_argument("--sa-steps", type=int, default=10_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenario", default="default")
    p.add_argument("--oracle-perception", action="store_true",
                   help="the twin's true mesh and pose instead of perception (isolates its error)")
    p.add_argument("--out", type=Path, default=Path("results/bench_trial.json"))
    return p.parse_args(argv)


def _peak_mib() -> dict[str, float]:
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    return {"process": own, "largest_child": children}


def main(argv=None) -> int:
    args = _parse(argv)
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(name)s: %(message)s")
    logging.getLogger("trial.run").setLevel(logging.INFO)
    config = SeriesConfig(args.scenario, "random", args.set, args.split, True, args.trials,
                          args.seed, TrialConfig(grasp_source="sa", sa_steps=args.sa_steps,
                                                 oracle_perception=args.oracle_perception))
    log_path = args.out.with_suffix(".sqlite")
    log_path.unlink(missing_ok=True)
    completer = VoxelShapeCompleter.from_checkpoint()
    rows = []
    start = time.perf_counter()
    with TrialLog(log_path) as log:
        for k, outcome in enumerate(run_series(load_scenario(args.scenario), config, log,
                                               completer)):
            r = outcome.result
            rows.append({"trial_id": outcome.trial_id, "object": outcome.choice.name,
                         "success": r.success, "failed_stage": r.failed_stage,
                         "reason": r.reason, "stage_times": r.record.stage_times,
                         "wall_time": outcome.wall_time,
                         "sim_time": (r.record.extra.get("execution") or {}).get("sim_time")})
            print(f"[{k + 1}/{args.trials}] {outcome.choice.name}: "
                  f"{'SUCCESS' if r.success else f'FAIL {r.failed_stage}: {r.reason}'} "
                  f"({outcome.wall_time:.0f} s)", flush=True)
    n, s = len(rows), sum(r["success"] for r in rows)
    low, high = wilson_interval(s, n)
    medians = {stage: float(np.median([r["stage_times"].get(stage, 0.0) for r in rows
                                       if stage in r["stage_times"]] or [np.nan]))
               for stage in STAGES}
    summary = {"trials": n, "successes": s, "rate": s / n, "wilson95": [low, high],
               "median_stage_times_s": medians,
               "median_trial_wall_s": float(np.median([r["wall_time"] for r in rows])),
               "total_wall_s": time.perf_counter() - start, "peak_memory_mib": _peak_mib(),
               "sa_steps": args.sa_steps, "set": args.set, "split": args.split,
               "oracle_perception": args.oracle_perception,
               "seed": args.seed, "rows": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=1))
    print(f"success {s}/{n} = {s / n:.0%}, Wilson 95% [{low:.0%}, {high:.0%}]")
    print("median stage times [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in medians.items()))
    print(f"peak memory [MiB]: {summary['peak_memory_mib']}; written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
