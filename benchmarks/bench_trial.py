"""Benchmark of whole grasp trials on the simulated station (not a test): success rate, failure
phases, and whether grasp quality predicts success.

Every object of ``--sets`` in ``--split`` (family-wise splits; or the ``--names`` given, object
names or mesh files), ``--poses`` seeded random upright poses each, one trial per (object,
pose) with camera perception, the default completion and the SA source at ``--sa-iterations``
iterations (40 000 = GraspIt!'s full schedule). Resumable: every finished trial is in the
SQLite log, and ``--resume`` skips the (object, pose) units already there.

    .venv/bin/python benchmarks/bench_trial.py --sets ycb,egad --split test --sa-iterations 40000
    .venv/bin/python benchmarks/bench_trial.py --resume            # after a kill, goes on

Reports (``results/bench_trial.json`` and printed): success rate with its Wilson 95 %
interval overall and per set and family, the histogram of failing stages (the judge's by
phase), the 2 x 2 table force closure of the executed grasp x success and the point-biserial
correlation of its epsilon with success, per-stage median times and peak memory; each trial's
line ends with the process's resident memory (a series in one process should stay flat).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import resource
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from models.shape_completion import DEFAULT_COMPLETION, make_completer
from objects import load_manifest, object_family
from objects.user import DEFAULT_USER_ROOT, UserMeshConfig, is_mesh_path, user_object
from station.scenario import load_scenario
from trial.cli import require_results, run_app, summary
from trial.grasp_sources.arguments import add_source_options, source_spec_from_args
from trial.log import TrialLog
from trial.run import STAGES, TrialConfig
from trial.series import SeriesConfig, run_series
from trial.stats import wilson_interval

SOURCE_DEFAULTS = {"--sa-iterations": 40_000}
"""The SA source's options here: GraspIt!'s full schedule, given as a number."""


def _parse(argv):
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--sets", default="ycb,egad")
    p.add_argument("--split", default="test")
    p.add_argument("--names", default=None, help="comma-separated object names or mesh files "
                                                 "instead of the sets' split")
    p.add_argument("--scale", type=float, default=1.0, help="of the mesh files, to metres")
    p.add_argument("--limit", type=int, default=None, help="at most N objects (listed order)")
    p.add_argument("--poses", type=int, default=1, help="random poses per object")
    add_source_options(p, sources=("sa",), defaults=SOURCE_DEFAULTS)
    p.add_argument("--seed", type=int, default=0, help="pose k of an object uses seed + k")
    p.add_argument("--scenario", default="default")
    p.add_argument("--objects-root", type=Path, default=Path("data/objects"))
    p.add_argument("--oracle-perception", action="store_true",
                   help="the twin's true mesh and pose instead of perception (isolates its error)")
    p.add_argument("--resume", action="store_true", help="keep the log, skip finished units")
    p.add_argument("--out", type=Path, default=Path("results/bench_trial.json"))
    return p.parse_args(argv)


def _units(args) -> list[tuple[str, str, str | None]]:
    """(set, name, root or None) of every object to try."""
    if args.names:
        units = []
        for name in args.names.split(","):
            if is_mesh_path(name):
                record = user_object(name, DEFAULT_USER_ROOT, UserMeshConfig(scale=args.scale))
                units.append(("user", record.name, str(DEFAULT_USER_ROOT.resolve())))
            else:
                record = next(r for r in load_manifest(args.objects_root) if r.name == name)
                units.append((record.set_name, name, None))
        return units[:args.limit]
    sets = [s.strip() for s in args.sets.split(",")]
    records = [r for r in load_manifest(args.objects_root)
               if r.set_name in sets and r.split == args.split]
    return [(r.set_name, r.name, None) for r in records][:args.limit]


def _peak_mib() -> dict[str, float]:
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    return {"process": own, "largest_child": children}


def _failure(row) -> str:
    if row.success:
        return "success"
    if row.failed_stage == "judge" and row.reason and ":" in row.reason:
        return f"judge: {row.reason.split(':')[0]}"  # the phase that failed
    return row.failed_stage or "unknown"


def _quality_vs_success(rows) -> dict:
    executed = [r for r in rows if r.epsilon is not None]
    table = Counter((bool(r.force_closure), bool(r.success)) for r in executed)
    out = {"executed": len(executed),
           "force_closure_x_success": {f"fc={fc},success={ok}": table[(fc, ok)]
                                       for fc in (True, False) for ok in (True, False)}}
    eps = np.array([r.epsilon for r in executed], dtype=float)
    ok = np.array([r.success for r in executed], dtype=float)
    if len(executed) > 2 and eps.std() > 0 and ok.std() > 0:
        out["point_biserial_eps_success"] = float(np.corrcoef(eps, ok)[0, 1])
    return out


def _median_or_none(values) -> float | None:
    """None for a stage no trial reached (JSON has no NaN)."""
    return float(np.median(values)) if values else None


def _rate(rows) -> dict:
    n, s = len(rows), sum(r.success for r in rows)
    low, high = wilson_interval(s, n) if n else (float("nan"), float("nan"))
    return {"trials": n, "successes": s, "rate": s / n if n else float("nan"),
            "wilson95": [low, high]}


def _rss_mib() -> float:
    """Resident memory of this process [MiB]."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def main(argv=None) -> int:
    args = _parse(argv)
    spec = source_spec_from_args("sa", args, defaults=SOURCE_DEFAULTS)  # --sa-iterations >= 1
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(name)s: %(message)s")
    logging.getLogger("trial.run").setLevel(logging.INFO)
    log_path = args.out.with_suffix(".sqlite")
    if not args.resume:
        log_path.unlink(missing_ok=True)
    completer = make_completer(DEFAULT_COMPLETION)
    base = load_scenario(args.scenario)
    base = dataclasses.replace(base, object=dataclasses.replace(
        base.object, root=str(args.objects_root.resolve())))  # the trials' objects too
    units = [(u, k) for u in _units(args) for k in range(args.poses)]
    start = time.perf_counter()
    with TrialLog(log_path) as log:
        done = {(r.object_name, r.seed) for r in log.trials()}
        for index, ((set_name, name, root), k) in enumerate(units):
            seed = args.seed + k
            if (name, seed) in done:
                continue
            scenario = base
            if root is not None:
                obj = dataclasses.replace(base.object, set=set_name, name=name, root=root)
                scenario = dataclasses.replace(base, object=obj)
            trial = TrialConfig(spec, oracle_perception=args.oracle_perception)
            config = SeriesConfig(args.scenario, None if root else name, set_name, None, True,
                                  1, seed, trial)
            for outcome in run_series(scenario, config, log, completer):
                r = outcome.result
                print(f"[{index + 1}/{len(units)}] {set_name}/{name} pose {k}: "
                      f"{'SUCCESS' if r.success else f'FAIL {r.failed_stage}: {r.reason}'} "
                      f"({outcome.wall_time:.0f} s, RSS {_rss_mib():.0f} MiB)", flush=True)
        rows = [r for r in log.trials() if (r.object_name, r.seed) in
                {(u[1], args.seed + k) for u, k in units}]
    require_results("bench_trial", [float(r.success) for r in rows])
    summary = {**_rate(rows), "per_set": {}, "per_family": {},
               "failures": dict(Counter(_failure(r) for r in rows).most_common()),
               "quality_vs_success": _quality_vs_success(rows),
               "median_stage_times_s": {
                   stage: _median_or_none([r.stage_times[stage] for r in rows
                                           if stage in r.stage_times])
                   for stage in STAGES},
               "wall_s_this_run": time.perf_counter() - start, "peak_memory_mib": _peak_mib(),
               "sa_iterations": spec.options.iterations, "sets": args.sets, "split": args.split,
               "completion": DEFAULT_COMPLETION, "oracle_perception": args.oracle_perception,
               "seed": args.seed, "poses": args.poses, "log": str(log_path)}
    for key, group in (("per_set", lambda r: r.object_set),
                       ("per_family", lambda r: f"{r.object_set}/"
                                                f"{object_family(r.object_set, r.object_name)}")):
        for value in sorted({group(r) for r in rows}):
            summary[key][value] = _rate([r for r in rows if group(r) == value])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=1))
    low, high = summary["wilson95"]
    print(f"success {summary['successes']}/{summary['trials']} = {summary['rate']:.0%}, "
          f"Wilson 95% [{low:.0%}, {high:.0%}]")
    for name, rate in summary["per_set"].items():
        print(f"  {name}: {rate['successes']}/{rate['trials']}")
    print("failures: " + ", ".join(f"{k} {v}" for k, v in summary["failures"].items()))
    print(f"grasp quality vs success: {summary['quality_vs_success']}")
    print("median stage times [s]: " + ", ".join(
        f"{k} {v:.2f}" for k, v in summary["median_stage_times_s"].items()))
    print(f"peak memory [MiB]: {summary['peak_memory_mib']}; written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(run_app(main))
