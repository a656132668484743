"""Materialize the object sets (YCB, EGAD-like, primitives) into a folder.

Example::

    python apps/make_objects.py --sets ycb,egad,primitives --out data/objects --seed 0

Writes ``<out>/<set>/<name>/`` (OBJ, convex collision pieces, SDF) and the manifests
``<out>/<set>/manifest.csv`` and ``<out>/manifest.csv``. See ``objects/README.md``.

``--list`` prints ``set,name,family,split`` of every object the options select, as CSV on
stdout, without building anything (a few seconds)::

    python apps/make_objects.py --list | grep ,test$
"""

from __future__ import annotations

import argparse
import csv
import logging
import sys
from dataclasses import replace
from pathlib import Path

from tqdm import tqdm

from objects import (
    SET_NAMES,
    CollisionConfig,
    EgadConfig,
    ObjectsError,
    ObjectSetConfig,
    assign_split,
    egad_name,
    materialize_objects,
    object_family,
    planned_names,
)
from trial.cli import run_app, summary

_log = logging.getLogger("make_objects")


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument(
        "--sets",
        default=",".join(SET_NAMES),
        help=f"comma-separated subset of {','.join(SET_NAMES)} (default: all)",
    )
    parser.add_argument("--out", type=Path, default=Path("data/objects"), help="output folder")
    parser.add_argument("--seed", type=int, default=0, help="seed of EGAD fields and CoACD")
    parser.add_argument("--egad-count", type=int, default=100, help="number of EGAD-like objects")
    parser.add_argument("--limit", type=int, default=None, help="at most N objects per set")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: <= 2)")
    parser.add_argument("--density", type=float, default=None, help="density [kg/m^3]")
    parser.add_argument(
        "--collision",
        choices=("coacd", "convex_hull"),
        default="coacd",
        help="collision geometry method",
    )
    parser.add_argument("--list", action="store_true",
                        help="print set,name,family,split as CSV and build nothing")
    parser.add_argument("--verbose", action="store_true", help="debug logging")
    return parser.parse_args(argv)


def _config(args: argparse.Namespace) -> ObjectSetConfig:
    sets = tuple(s.strip() for s in args.sets.split(",") if s.strip())
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    config = ObjectSetConfig(
        root=args.out,
        sets=sets,
        seed=args.seed,
        limit=args.limit,
        collision=CollisionConfig(method=args.collision, seed=args.seed),
        egad=EgadConfig(count=args.egad_count),
    )
    if args.workers is not None:
        config = replace(config, workers=args.workers)
    if args.density is not None:
        config = replace(config, density=args.density)
    return config


def main(argv: list[str] | None = None) -> int:
    args = _parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        config = _config(args)
    except (ObjectsError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if args.list:
        return _list(config)
    _log.info("materializing %s into %s (seed %d)", ",".join(config.sets), config.root, config.seed)
    bars: dict[str, tqdm] = {}

    def progress(set_name: str, done: int, total: int) -> None:
        bar = bars.get(set_name)
        if bar is None:
            bar = bars[set_name] = tqdm(total=total, desc=set_name, unit="obj")
        bar.update(done - bar.n)
        if done == total:
            bar.close()

    try:
        result = materialize_objects(config, progress=progress)
    except ObjectsError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for set_name, seconds in result.set_seconds.items():
        rows = [r for r in result.records if r.set_name == set_name]
        print(
            f"{set_name:10s} {len(rows):4d} objects  {sum(r.watertight for r in rows):4d} "
            f"watertight  {sum(r.fits_hand for r in rows):4d} fit the hand  {seconds:7.1f} s"
        )
    for key, message in sorted(result.failures.items()):
        print(f"FAILED {key}: {message}", file=sys.stderr)
    print(f"manifest: {result.manifest_path}")
    return 0 if result.success else 1


def _list(config: ObjectSetConfig) -> int:
    writer = csv.writer(sys.stdout, lineterminator="\n")
    writer.writerow(("set", "name", "family", "split"))
    for set_name in config.sets:
        for key in planned_names(set_name, config):
            name = egad_name(config.seed, int(key)) if set_name == "egad" else key
            writer.writerow((set_name, name, object_family(set_name, name),
                             assign_split(set_name, name)))
    return 0


if __name__ == "__main__":
    sys.exit(run_app(main))
