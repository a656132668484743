"""Make the Multi-FinGAN training data: rendered views and labelled force-closure grasps.

    .venv/bin/python apps/make_grasp_data.py --split train [--out data/grasps]
        [--objects N | NAME,NAME,...] [--views 20] [--grasps 120] [--sa-runs 0]
        [--workers 2 | --ray-address ADDR] [--seed 0] [--resume]

Per object of the split (family-wise splits of `make objects`; primitives need no files): V
views through the twin's D435 and the trial's own perception, and grasps from the sampler and
the simulated-annealing baseline, kept when force closure after close-hand and labelled with
their taxonomy class (`grasp_data`). A finished object is written at once and atomically, so a
killed run goes on with `--resume`. Writes `<out>/<split>/objects/<name>/`, `<out>/<split>/
index.json` and the dataset card `<out>/README.md`. Exit status: 0 when every object was made,
1 when some failed (listed), 2 on bad options.
"""

from __future__ import annotations

import argparse
import logging
import os
import shlex
import sys
import time
from pathlib import Path

from tqdm import tqdm

from grasp_data.card import record_run, write_card
from grasp_data.config import GraspSearchConfig, RenderedViewConfig
from grasp_data.errors import DatasetExistsError, GraspDataError
from grasp_data.pipeline import ObjectTask, run_tasks
from grasp_data.store import build_index, complete_objects, remove_partial
from trial.cli import run_app, summary

SETS = ("ycb", "egad", "primitives")


def _parse(argv):
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--split", required=True, choices=("train", "val", "test"))
    p.add_argument("--out", type=Path, default=Path("data/grasps"))
    p.add_argument("--objects", default=None,
                   help="the first N objects of the split, or comma-separated names")
    p.add_argument("--sets", default="ycb,egad", help=f"object sets ({', '.join(SETS)})")
    p.add_argument("--objects-root", type=Path, default=Path("data/objects"))
    p.add_argument("--views", type=int, default=RenderedViewConfig().count)
    p.add_argument("--grasps", type=int, default=GraspSearchConfig().target,
                   help="grasps to keep per object (the sampler stops there)")
    p.add_argument("--sa-runs", type=int, default=GraspSearchConfig().sa_runs,
                   help="simulated-annealing runs per object (GraspIt!'s full schedule each)")
    p.add_argument("--workers", type=int, default=2,
                   help="local processes (with --ray-address local: the CPUs Ray starts with)")
    p.add_argument("--ray-address", default=None,
                   help="run each object as a Ray task on this cluster ('local': start one "
                        "here); needs `pip install ray` and an output folder every node sees")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resume", action="store_true",
                   help="keep the objects already made under --out and make the rest")
    p.add_argument("--verbose", action="store_true")
    return p.parse_args(argv)


def _objects(args) -> list[tuple[str, str]]:
    """(set, name) of the objects to make, in manifest order."""
    from objects import load_manifest
    from objects.primitives import PRIMITIVES
    from objects.splits import assign_split

    sets = [s.strip() for s in args.sets.split(",") if s.strip()]
    bad = [s for s in sets if s not in SETS]
    if bad:
        raise GraspDataError(f"unknown object set(s) {bad}; valid: {', '.join(SETS)}")
    entries = []
    if "primitives" in sets:
        entries += [("primitives", s.name, assign_split("primitives", s.name))
                    for s in PRIMITIVES]
    mesh_sets = [s for s in sets if s != "primitives"]
    if mesh_sets:
        entries += [(r.set_name, r.name, r.split) for r in load_manifest(args.objects_root)
                    if r.set_name in mesh_sets and r.fits_hand]
    names_given = args.objects is not None and not args.objects.isdigit()
    if names_given:
        wanted = [n.strip() for n in args.objects.split(",") if n.strip()]
        by_name = {n: (s, n, sp) for s, n, sp in entries}
        if "primitives" not in sets:
            by_name.update({s.name: ("primitives", s.name, assign_split("primitives", s.name))
                            for s in PRIMITIVES})
        missing = [n for n in wanted if n not in by_name]
        if missing:
            raise GraspDataError(f"unknown object(s) {missing} in sets {sets} (see "
                                 "`apps/make_objects.py --list`)")
        chosen = [by_name[n] for n in wanted]
        other = [f"{n} ({sp})" for _, n, sp in chosen if sp != args.split]
        if other:
            raise GraspDataError(f"object(s) {other} are not in split {args.split!r}: mixing "
                                 "splits would leak families between them")
    else:
        chosen = [e for e in entries if e[2] == args.split]
        if args.objects is not None:
            chosen = chosen[:int(args.objects)]
    if not chosen:
        raise GraspDataError(f"no objects in split {args.split!r} of sets {sets} (run `make "
                             "objects` for ycb and egad)")
    return [(s, n) for s, n, _ in chosen]


def main(argv=None) -> int:
    args = _parse(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(asctime)s %(name)s: %(message)s")
    try:
        views = RenderedViewConfig(count=args.views)
        search = GraspSearchConfig(target=args.grasps, sa_runs=args.sa_runs)
        if args.workers < 1:
            raise GraspDataError(f"--workers must be >= 1, got {args.workers}")
        objects = _objects(args)
        done = set(complete_objects(args.out, args.split))
        if done and not args.resume:
            raise DatasetExistsError(f"{args.out / args.split} already holds {len(done)} "
                                     "objects; pass --resume to make the rest, or a new --out")
    except GraspDataError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    removed = remove_partial(args.out, args.split)
    if removed:
        print(f"removed {removed} partial object folder(s) of a killed run")
    todo = [(s, n) for s, n in objects if n not in done]
    print(f"{args.split}: {len(objects)} objects, {len(objects) - len(todo)} already made, "
          f"{len(todo)} to make ({args.views} views, {args.grasps} grasps, {args.sa_runs} SA "
          f"runs each, {args.workers} workers)")
    tasks = [ObjectTask(s, n, args.split, str(args.out), views, search, args.seed,
                        str(args.objects_root)) for s, n in todo]
    failed = []
    start = time.perf_counter()
    command = "apps/make_grasp_data.py " + " ".join(shlex.quote(a) for a in (argv or
                                                                               sys.argv[1:]))
    run_id = f"{time.strftime('%Y%m%dT%H%M%S', time.gmtime())}-{os.getpid()}"
    made = [0]
    with tqdm(total=len(tasks), unit="obj", desc=args.split) as bar:
        def on_done(summary):
            made[0] += "error" not in summary
            record_run(args.out, args.split, command, time.perf_counter() - start, made[0],
                       len(failed) + ("error" in summary), run_id, finished=False)
            if "error" in summary:
                failed.append(summary)
                tqdm.write(f"{summary['name']}: FAILED ({summary['error']})")
            else:
                tqdm.write(f"{summary['name']}: {summary['views_ok']}/{summary['views']} views, "
                           f"{summary['grasps']} grasps "
                           f"({summary['timings_s']['total']:.0f} s)")
            bar.update(1)
        try:
            run_tasks(tasks, args.workers, on_done, args.ray_address)
        except KeyboardInterrupt:
            print("interrupted: the objects finished so far are kept; rerun with --resume")
            return 130
    wall = time.perf_counter() - start
    index = build_index(args.out, args.split)
    record_run(args.out, args.split, command, wall, len(tasks) - len(failed), len(failed),
               run_id)
    card = write_card(args.out, command, {args.split: wall}, args.seed)
    print(f"made {len(tasks) - len(failed)} objects in {wall / 60:.1f} min; index {index}; "
          f"card {card}")
    if failed:
        print(f"{len(failed)} object(s) failed: " + ", ".join(f["name"] for f in failed),
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(run_app(main, errors=(GraspDataError,)))
