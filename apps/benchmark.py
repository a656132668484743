"""The experiment that decides: Table I (grasp quality, sampling time), Table II (ablations),
a Table III analogue (physics success in the twin), the full model against its variants (e.g.
untrained) and Fig. 5, over an object split.

    .venv/bin/python apps/benchmark.py --sources multifingan,sa --split test --sets ycb,egad \\
        --poses 2 --out results/benchmark/ [--workers 2 | --ray-address HOST:6379] [--resume]
    .venv/bin/python apps/benchmark.py --out results/benchmark/ --report-only

Per object and pose, each source is one unit: 5 rendered views x 110 grasps (SA: its full
schedule on the first view), sampled by the trial's own grasp source on each view's crop, table
plane and completed mesh, evaluated on the true mesh twice (the paper's Table I, and only the
grasps the trial's table filter keeps, closed with the true table), then the stack's trial with
that source in the twin (camera perception, strict judge). Every finished unit is one row of
the SQLite trial log ``<out>/trials.sqlite`` (WAL); after a kill, ``--resume`` runs only the
units not there. The report (``<out>/report.md``, ``report.json``, PNGs) is written at the
end, or alone with ``--report-only``; ``apps/trial_report.py --log <out>/trials.sqlite`` reads
the same log.

Exit 0 when done (units that raised are listed; ``--resume`` retries them), 1 when no unit
finished, 2 on bad input.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from trial import inputs
from trial.cli import require_results, run_app, summary
from trial.grasp_sources import MultiFinGanOptions, SourceSpec, grasp_source_names
from trial.grasp_sources.arguments import (
    add_source_options,
    check_source_options,
    source_spec_from_args,
)

OWN_OPTIONS = ("--grasps",)
"""Source options this program sets itself: Table I's grasps per view."""


def _parse(argv):
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--sources", default="multifingan,sa", help="comma-separated grasp sources")
    p.add_argument("--sets", default="ycb,egad", help="comma-separated object sets")
    p.add_argument("--split", default="test", help="train, val or test (primitives: all)")
    p.add_argument("--poses", type=int, default=2, help="seeded random poses per object")
    p.add_argument("--objects", type=int, default=None, help="at most N objects per set")
    p.add_argument("--names", default=None, help="comma-separated: only these objects")
    p.add_argument("--views", type=int, default=5)
    p.add_argument("--grasps", type=int, default=110,
                   help="grasps per view on Table I's views, for a source that samples a "
                        "number per view (multifingan; its physics trial samples its own "
                        "default on its one view)")
    add_source_options(p, skip=OWN_OPTIONS)  # every registered source's, e.g. SA's, MF's
    p.add_argument("--ablation", action="append", default=[], metavar="NAME=CHECKPOINT",
                   help="a Table II variant, run on EGAD as source multifingan:NAME")
    p.add_argument("--variant", action="append", default=[], metavar="NAME=CHECKPOINT",
                   help="Multi-FinGAN with another checkpoint, run on every set as source "
                        "multifingan:NAME and paired with the full model (e.g. untrained)")
    p.add_argument("--no-trial", action="store_true",
                   help="Table I metrics only (no physics trial)")
    p.add_argument("--seed", type=int, default=0, help="pose k of an object uses seed + k")
    p.add_argument("--scenario", default="default")
    p.add_argument("--objects-root", type=Path, default=Path("data/objects"))
    p.add_argument("--data", type=Path, default=Path("data/grasps"),
                   help="Multi-FinGAN's training data (apps/make_grasp_data.py --out): the "
                        "report compares the generated grasps' shapes with its train split's, "
                        "where it is there")
    p.add_argument("--out", type=Path, default=Path("results/benchmark"))
    p.add_argument("--workers", type=int, default=2, help="local processes")
    p.add_argument("--ray-address", default=None,
                   help="run the units as Ray tasks on this cluster (e.g. HOST:6379, auto)")
    p.add_argument("--resume", action="store_true", help="finish the run in --out")
    p.add_argument("--report-only", action="store_true", help="write the report of --out")
    p.add_argument("--verbose", action="store_true")
    return p.parse_args(argv)


SETS = ("ycb", "egad", "primitives")
SPLITS = ("train", "val", "test")


def _choice(option: str, text: str, valid) -> tuple[str, ...]:
    values = tuple(v.strip() for v in text.split(",") if v.strip())
    bad = [v for v in values if v not in valid]
    if bad or not values:
        raise inputs.InputError(f"{option} {text}: valid are {', '.join(valid)}")
    return values


def _named_checkpoints(option: str, texts) -> list[tuple[str, str]]:
    """(NAME, absolute path) of each NAME=CHECKPOINT, a Multi-FinGAN checkpoint loaded."""
    out = []
    for text in texts:
        name, _, path = text.partition("=")
        if not name or not path or not name.replace("_", "").replace("-", "").isalnum():
            raise inputs.InputError(f"{option} {text}: give NAME=CHECKPOINT (NAME of letters, "
                                    "digits, - and _)")
        spec = SourceSpec("multifingan", MultiFinGanOptions(checkpoint=str(Path(path))))
        check_source_options(spec)  # an InputError naming --checkpoint
        out.append((name, str(Path(path).resolve())))
    return out


def _config(args):
    from experiment import BenchmarkConfig

    sources = _choice("--sources", args.sources, grasp_source_names())  # the trial's registry
    sets = _choice("--sets", args.sets, SETS)
    _choice("--split", args.split, SPLITS)
    for name, value, low in (("--poses", args.poses, 1), ("--views", args.views, 1),
                             ("--grasps", args.grasps, 1), ("--workers", args.workers, 1)):
        inputs.check_number(name, value, low, None, integer=True)
    if args.objects is not None:
        inputs.check_number("--objects", args.objects, 1, None, integer=True)
    specs = tuple(source_spec_from_args(name, args, others="ignore", resolve_paths=True,
                                        skip=OWN_OPTIONS)
                  for name in grasp_source_names())  # each source's options, in range
    ablations = _named_checkpoints("--ablation", args.ablation)
    variants = _named_checkpoints("--variant", args.variant)
    names = [name for name, _ in ablations + variants]
    if len(set(names)) < len(names):
        raise inputs.InputError(f"--ablation/--variant names {', '.join(names)}: each NAME is "
                                "the source multifingan:NAME and must be given once")
    for spec in specs:  # the sources that run, and any other given an option
        if spec.name in sources or spec != SourceSpec(spec.name):
            check_source_options(spec)  # e.g. --checkpoint loaded
    return BenchmarkConfig(
        sources=sources, sets=sets, split=args.split, poses=args.poses, views=args.views,
        grasps=args.grasps, options=specs,
        ablations=tuple(ablations), variants=tuple(variants), seed=args.seed,
        scenario=args.scenario,
        objects_root=str(args.objects_root), objects=args.objects,
        physics_trial=not args.no_trial,
        names=tuple(n.strip() for n in args.names.split(",")) if args.names else ())


def _main(argv=None) -> int:
    from experiment import benchmark_rows, run_benchmark, write_report
    from experiment.report import EXCLUDED_STAGES
    from trial.log import TrialLog

    args = _parse(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(asctime)s %(name)s: %(message)s")
    log_path = args.out / "trials.sqlite"
    config = None
    if not args.report_only:
        config = _config(args)
        inputs.check_scenario([config.scenario])
        inputs.check_output("--out", log_path)
        run = run_benchmark(config, log_path, workers=args.workers,
                            ray_address=args.ray_address, resume=args.resume)
        print(f"{run.finished} units finished in {run.wall_s / 60:.1f} min, {run.already} "
              f"were in the log, {len(run.failed)} raised"
              + "".join(f"\n  {key}: {error}" for key, error in run.failed))
    elif not log_path.exists():
        raise inputs.InputError(f"--report-only: no log {log_path}; run the benchmark first")
    with TrialLog(log_path) as log:
        rows = benchmark_rows(log, config)
    measured = [r.extra["benchmark"]["quality"].get("eps10") for r in rows]
    measured += [float(r.success) for r in rows if r.failed_stage not in EXCLUDED_STAGES]
    require_results("benchmark", measured)
    from grasp_data.card import split_shapes
    report, files = write_report(rows, args.out, config, split_shapes(args.data, "train"))
    print(Path(args.out / "report.md").read_text())
    print("wrote " + ", ".join(str(f) for f in files))
    return 0


def main(argv=None) -> int:
    """The program: its exit status (see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
