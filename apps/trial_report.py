"""Success rates of the logged trials per grasp source and object, with Wilson intervals.

    .venv/bin/python apps/trial_report.py --log results/trials.sqlite --by source,object
    .venv/bin/python apps/trial_report.py --trial 12 --check-limits
    .venv/bin/python apps/trial_report.py --plots results/report

Prints the table and the failing stages per source and writes the table as CSV (default
``trials_report.csv`` next to the log; a filtered report is named after its filters, e.g.
``trials_report_source-sa_set-ycb.csv``, so it never overwrites another). ``--trial ID`` prints
one trial (a wrong id lists the ids there are); with ``--check-limits`` its commanded trajectory
is checked against the Franka limits. Trials stopped by a signal (``aborted``) are counted among
the failing stages but left out of the success rates.
``--plots DIR`` writes PNGs (``trial.report_plots``): success by source and object set with
Wilson intervals, the executed grasps' epsilon and interpenetration, stage times. The trial ids
of each group are listed under the table.
Exit codes: 0 done (limits respected), 1 limits violated, 2 bad input (e.g. no log).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from dataclasses import asdict
from pathlib import Path

from trial.cli import run_app, summary
from trial.log import TrialLog, id_ranges
from trial.stats import (
    failure_counts,
    format_failures,
    format_success_table,
    success_table,
    write_success_csv,
)

BY = {"source": ("mode",), "object": ("setup", "object_name"),
      "source,object": ("mode", "object_name")}
"""Groupings; ``mode`` = source/perception/station and ``setup`` = perception/station, so
camera and oracle-perception trials (and simulated and hardware ones) are never pooled."""


def _main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--log", type=Path, default=Path("results/trials.sqlite"))
    p.add_argument("--csv", type=Path, help="CSV to write (default: next to the log)")
    p.add_argument("--by", choices=sorted(BY), default="source,object")
    p.add_argument("--source", help="only this grasp source")
    p.add_argument("--set", dest="object_set", help="only this object set")
    p.add_argument("--split", help="only this split")
    p.add_argument("--trial", type=int, help="print this trial instead of the table")
    p.add_argument("--check-limits", action="store_true",
                   help="with --trial: check its commanded trajectory against Franka's limits")
    p.add_argument("--replay", type=Path, default=None,
                   help="with --trial: write a Meshcat HTML replay of its arm motion")
    p.add_argument("--plots", type=Path, default=None,
                   help="write PNGs of the (filtered) trials into this folder")
    args = p.parse_args(argv)
    if (args.check_limits or args.replay) and args.trial is None:
        p.error("--check-limits and --replay need --trial ID")
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if not args.log.is_file():
        print(f"error: no trial log at {args.log}; run trials first or pass --log PATH",
              file=sys.stderr)
        return 2
    with TrialLog(args.log) as log:
        if args.trial is not None:
            code = _show_trial(log, args.trial, args.check_limits)
            if args.replay is not None:
                _replay(log, args.trial, args.replay)
            return code
        filters = {k: v for k, v in (("grasp_source", args.source),
                                     ("object_set", args.object_set),
                                     ("split", args.split)) if v is not None}
        rows = log.trials(**filters)
    table = success_table(rows, by=BY[args.by])
    print(f"{len(rows)} trials in {args.log}\n")
    print(format_success_table(table))
    print("\ntrial ids (for --trial ID):")
    groups: dict[str, list[int]] = {}
    for row in rows:
        groups.setdefault(f"{row.grasp_source} / {row.object_set}", []).append(row.id)
    for key, ids in sorted(groups.items()):
        print(f"  {key}: {id_ranges(ids)}")
    print("\nfailing stages:")
    print(format_failures(failure_counts(rows, by="mode"), by="mode"))
    if args.plots is not None:
        from trial.report_plots import write_report_plots
        for path in write_report_plots(rows, args.plots):
            print(f"wrote {path}")
    out = write_success_csv(args.csv or args.log.parent / _csv_name(filters), table,
                            by=BY[args.by])
    print(f"\nwrote {out}")
    return 0


def _csv_name(filters: dict) -> str:
    short = {"grasp_source": "source", "object_set": "set", "split": "split"}
    return "trials_report" + "".join(f"_{short[k]}-{v}" for k, v in filters.items()) + ".csv"


def _replay(log: TrialLog, trial_id: int, out: Path) -> None:
    from trial.replay import replay_html

    t, q = log.trajectory(trial_id)
    html = replay_html(log.trial(trial_id).extra.get("scenario_yaml", ""), t, q)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(html)
    print(f"wrote replay {out}")


def _show_trial(log: TrialLog, trial_id: int, check_limits: bool) -> int:
    row = asdict(log.trial(trial_id))
    if row["extra"].get("scenario_yaml"):  # long; kept for --replay
        row["extra"]["scenario_yaml"] = f"<{len(row['extra']['scenario_yaml'])} characters>"
    print(json.dumps(row, indent=2))
    if not check_limits:
        return 0
    t, q = log.trajectory(trial_id)
    try:
        from motion.limits import check_command_stream
    except ImportError as err:
        print(f"error: cannot import motion.limits ({err})", file=sys.stderr)
        return 2
    result = check_command_stream(t, q)
    verdict = "within" if result.success else "VIOLATES"
    print(f"trial {trial_id}: {len(t)} commands, {verdict} Franka limits: {result.status}")
    return 0 if result.success else 1


def main(argv=None) -> int:
    """The program: its exit status (see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
