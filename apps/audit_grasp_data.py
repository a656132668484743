"""Physics audit of the Multi-FinGAN training data: does each grasp the data teach hold in the twin?

    .venv/bin/python apps/audit_grasp_data.py --split val --grasps 140 [--data data/grasps]
        [--seed 0] [--log results/grasp_audit.sqlite] [--out results/grasp_audit/val]
        [--resume] [--report-only]

Draws --grasps grasps of the split stratified by taxonomy class and approach (from above / the
side / below) across objects, and runs one trial of each (``grasp_data.audit``): the object at
its view's resting pose, oracle perception, the grasp as the only candidate, planned, executed
and judged as every trial is. Every trial goes to the SQLite trial log (--log); --resume skips
the grasps the log holds. The report (at the end, or alone with --report-only) is written to
--out: report.md, report.json, report.png and outcomes.json (per grasp: object, index,
success, reason). Exit status: 0 done, 2 bad input (nothing run), 130 / 143 stopped by a signal
(the trial then is logged as aborted; --resume runs it again).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from trial import inputs
from trial.cli import run_app, summary

_log = logging.getLogger("audit_grasp_data")
SPLITS = ("train", "val")
DEFAULT_LOG = Path("results/grasp_audit.sqlite")


def _parse(argv):
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--split", default="val", help=f"{' or '.join(SPLITS)} (default: val)")
    p.add_argument("--data", type=Path, default=Path("data/grasps"),
                   help="the grasp data (apps/make_grasp_data.py --out; default: data/grasps)")
    p.add_argument("--grasps", type=int, default=140,
                   help="grasps to audit, stratified by class and approach (default: 140)")
    p.add_argument("--seed", type=int, default=0, help="seed of the stratified draw")
    p.add_argument("--log", type=Path, default=DEFAULT_LOG, help="SQLite trial log")
    p.add_argument("--out", type=Path, default=None,
                   help="report folder (default: results/grasp_audit/<split>)")
    p.add_argument("--scenario", nargs="+", default=["default"], metavar="NAME|FILE",
                   help="scenario of the trials (default: default, the data's own)")
    p.add_argument("--objects-root", type=Path, default=Path("data/objects"),
                   help="where the object sets are (default: data/objects)")
    p.add_argument("--resume", action="store_true",
                   help="skip the grasps the log already holds with a verdict")
    p.add_argument("--report-only", action="store_true",
                   help="write the report of what the log holds; run nothing")
    p.add_argument("--verbose", action="store_true", help="log every library message")
    return p.parse_args(argv)


def _checked(args):
    """Every input checked before any trial; (scenario, catalogue, config, series key)."""
    from grasp_data.audit import AuditConfig, cell_hash, series_key
    from grasp_data.audit_draw import load_catalogue
    from grasp_data.store import complete_objects

    inputs.check_number("--grasps", args.grasps, 1, integer=True)
    if not args.data.is_dir():
        raise inputs.InputError(f"--data {args.data} is not a directory (make the data with "
                                "apps/make_grasp_data.py --out DIR)")
    made = [s for s in SPLITS if complete_objects(args.data, s)]
    if args.split not in SPLITS:
        raise inputs.InputError(f"--split {args.split!r} is not a split of the grasp data; "
                                f"valid: {', '.join(SPLITS)}")
    if args.split not in made:
        raise inputs.InputError(f"--split {args.split}: {args.data} holds no complete object "
                                f"of it (made: {', '.join(made) or 'none'})")
    if args.report_only and args.resume:
        raise inputs.InputError("--resume is for an audit run, not --report-only")
    if args.report_only and not args.log.is_file():
        raise inputs.InputError(f"--report-only: no trial log {args.log}; run the audit first")
    inputs.check_output("--log", args.log)
    if args.out.exists() and not args.out.is_dir():
        raise inputs.InputError(f"--out {args.out} is a file; give a folder")
    scenario = inputs.check_scenario(args.scenario)
    catalogue = load_catalogue(args.data, args.split)
    _check_objects(catalogue, args.objects_root)
    config = AuditConfig(" + ".join(args.scenario), objects_root=str(args.objects_root.resolve()))
    return scenario, catalogue, config, series_key(args.split, config, cell_hash(scenario))


def _check_objects(catalogue, root: Path) -> None:
    from objects.errors import ObjectsError
    from trial.setup import object_names

    for object_set in sorted({g.set for g in catalogue} - {"primitives"}):
        try:
            known = set(object_names(object_set, None, root))
        except ObjectsError as error:  # e.g. no manifest
            raise inputs.InputError(f"--objects-root {root}: {error} (run `make objects`)") \
                from error
        missing = sorted({g.object for g in catalogue if g.set == object_set} - known)
        if missing:
            raise inputs.InputError(f"--objects-root {root} lacks {len(missing)} {object_set} "
                                    f"objects of the data, e.g. {', '.join(missing[:3])}")


def _line(k: int, total: int, outcome, elapsed: float) -> str:
    from planner.grasp_stats import APPROACH_KINDS

    g, result = outcome.grasp, outcome.result
    if result is None:
        verdict = "NOT RUN (its view's pose collides in this scenario)"
    elif result.success:
        verdict = "SUCCESS"
    else:
        verdict = f"FAIL at {result.failed_stage}: {result.reason}"
    turn = None if result is None else result.record.extra["audit"]["settle_turn_deg"]
    if turn is not None and turn >= 1.0:
        verdict += f" [the object turned {turn:.0f} deg settling]"
    left = elapsed / k * (total - k)
    return (f"[{k}/{total}] {g.key} {g.class_name} from {APPROACH_KINDS[g.approach]}, eps "
            f"{g.epsilon:.3g}{', palm' if g.palm_contact else ''}: {verdict} "
            f"({outcome.wall_time:.0f} s; {elapsed / 60:.1f} min so far, ~{left / 60:.1f} min "
            "left)")


def _report(args, catalogue, key) -> None:
    from grasp_data.audit_report import audit_report, audit_rows, stratum_shares, write_report
    from trial.log import TrialLog

    with TrialLog(args.log) as log:
        rows = audit_rows(log, key)
    report = audit_report(rows, args.split, key, stratum_shares(catalogue))
    paths = write_report(report, rows, args.out)
    if report["n"]:
        print(f"{args.split}: {report['successes']}/{report['n']} audited grasps held = "
              f"{report['rate']:.0%} (Wilson 95 % [{report['low']:.0%}, {report['high']:.0%}]); "
              f"{report['seconds_per_grasp']['median']:.0f} s per grasp (median)")
    else:
        print(f"{args.split}: no audited grasp in {args.log} yet")
    print(f"report: {', '.join(str(p) for p in paths)}")


def _main(argv=None) -> int:
    args = _parse(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
                        datefmt="%H:%M:%S")
    args.out = args.out or Path("results/grasp_audit") / args.split
    scenario, catalogue, config, key = _checked(args)
    if args.report_only:
        _report(args, catalogue, key)
        return 0
    import numpy as np

    from grasp_data.audit import audited, run_audit
    from grasp_data.audit_draw import stratified_draw
    from trial.log import TrialLog
    from trial.stop import exit_code, stop_on_signals

    drawn = stratified_draw(catalogue, args.grasps, np.random.default_rng(args.seed))
    with TrialLog(args.log) as log:
        done = audited(log, key)
        logged = [g for g in drawn if done.get(g.key) == g.fingerprint]
        if logged and not args.resume:
            raise inputs.InputError(f"{args.log} already holds {len(logged)} of the drawn "
                                    "grasps; pass --resume to audit the rest, or a new --log")
        strata = len({g.stratum for g in catalogue})
        todo = len(drawn) - len(logged)
        print(f"{args.split}: {len(catalogue)} grasps of {len({g.object for g in catalogue})} "
              f"objects in {strata} strata (class x approach); {len(drawn)} drawn (seed "
              f"{args.seed}), {len(logged)} already in {args.log}, {todo} to audit", flush=True)
        start = time.perf_counter()
        with stop_on_signals() as stop:
            for k, outcome in enumerate(run_audit(scenario, drawn, args.split, config, log,
                                                  args.resume, stop), start=1):
                print(_line(k, todo, outcome, time.perf_counter() - start), flush=True)
    _report(args, catalogue, key)
    return exit_code(stop)


def main(argv=None) -> int:
    """The program: its exit status (module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
