"""Benchmark (not a test): how long a trial runs between two reads of its stop request, per
stage, i.e. how long a Ctrl-C or SIGTERM waits before the current step ends.

    .venv/bin/python benchmarks/bench_stop_latency.py --set ycb --split val --object 025_mug \
        --grasp-source multifingan

One trial (seed ``--seed``, the app's defaults otherwise) with a stop request that is never
set but records the wall time of every read (``StopRequest.requested``, ``check``). Printed
per region of the trial (a stage, or what runs between two stages' checks): the reads, the
longest gap between two reads and the log lines of that gap (what ran in it). A gap is the
longest a stop could wait there, plus the time to come to rest (a streaming motion's ramp).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import time
from itertools import pairwise
from pathlib import Path

from models.shape_completion import DEFAULT_COMPLETION, make_completer
from objects import load_manifest
from station.scenario import ObjectConfig, load_scenario
from trial.cli import run_app, summary
from trial.grasp_sources.arguments import add_source_options, source_spec_from_args
from trial.run import TrialConfig
from trial.series import SeriesConfig, run_series_trial
from trial.stop import StopRequest


class RecordingStop(StopRequest):
    """A stop request never set that records ``(wall time, region)`` at every read."""

    def __init__(self) -> None:
        super().__init__()
        self.region = "start"
        self.reads: list[tuple[float, str]] = [(time.perf_counter(), "start")]

    @property
    def requested(self) -> bool:
        self.reads.append((time.perf_counter(), self.region))
        return self.signum is not None

    def check(self, where: str) -> None:
        self.region = _region(where)
        self.reads.append((time.perf_counter(), self.region))
        super().check(where)


def _region(where: str) -> str:
    """"before evaluation" -> "evaluation"; "after perception" -> "after perception";
    "before execution phase close" -> "execution close"."""
    if where.startswith("before execution phase "):
        return "execution " + where.removeprefix("before execution phase ")
    return where.removeprefix("before ")


class _Lines(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.lines: list[tuple[float, str]] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append((time.perf_counter(), f"{record.name}: {record.getMessage()}"[:150]))


def gaps(reads: list[tuple[float, str]]) -> dict[str, dict]:
    """Per region (of the read that opens the gap): reads, longest gap [s] and its span."""
    out: dict[str, dict] = {}
    for (t0, region), (t1, _) in pairwise(reads):
        row = out.setdefault(region, {"reads": 0, "longest_s": 0.0, "span": (t0, t0)})
        row["reads"] += 1
        if t1 - t0 > row["longest_s"]:
            row["longest_s"], row["span"] = t1 - t0, (t0, t1)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--set", default="ycb")
    p.add_argument("--split", default="val")
    p.add_argument("--object", default="025_mug")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenario", default="default")
    p.add_argument("--grasp-source", default="multifingan")
    p.add_argument("--objects-root", type=Path, default=Path("data/objects"))
    p.add_argument("--out", type=Path, default=None, help="also write the gaps as JSON here")
    add_source_options(p)
    args = p.parse_args(argv)
    spec = source_spec_from_args(args.grasp_source, args)
    if not any(r.set_name == args.set and r.name == args.object
               for r in load_manifest(args.objects_root)):  # no manifest: says `make objects`
        p.error(f"no object {args.set}/{args.object} under {args.objects_root}")
    scenario = load_scenario(args.scenario)
    scenario = dataclasses.replace(scenario, object=dataclasses.replace(
        scenario.object or ObjectConfig(), root=str(args.objects_root)))
    logging.basicConfig(level=logging.WARNING)
    lines = _Lines()
    logging.getLogger().addHandler(lines)
    for name in ("trial", "planner", "motion", "models", "station", "perception"):
        logging.getLogger(name).setLevel(logging.INFO)
    completer = make_completer(DEFAULT_COMPLETION)
    config = SeriesConfig(args.scenario, args.object, args.set, args.split, None, 1, args.seed,
                          TrialConfig(spec))
    stop = RecordingStop()
    trial = run_series_trial(scenario, config, 0, completer, stop=stop)
    stop.reads.append((time.perf_counter(), "end"))
    result = trial.result
    print(f"{args.set}/{args.object} seed {args.seed}, {spec.name}: "
          f"{'success' if result.success else f'{result.failed_stage}: {result.reason}'}")
    table = gaps(stop.reads)
    for region, row in table.items():
        t0, t1 = row["span"]
        print(f"{region:28s} {row['reads']:7d} reads, longest gap {row['longest_s']:6.2f} s")
        if row["longest_s"] > 0.5:
            for t, line in lines.lines:
                if t0 <= t <= t1:
                    print(f"    +{t - t0:5.2f} s  {line}")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({r: {"reads": v["reads"], "longest_s": v["longest_s"]}
                                        for r, v in table.items()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(run_app(main))
