"""Make shape-completion training data: synthetic partial views of the object sets.

Example::

    python apps/make_completion_data.py --objects data/objects --split train --views 24 \
        --out data/completion/train.npz --seed 0

For each object of the split (YCB, EGAD-like, primitives), ``--views`` random poses are seen
from a 45 deg-elevation camera at a random azimuth; the ray-cast visible points are voxelised
in the view-aligned grid (input) together with the full mesh's occupancy (target).
``--procedural N`` adds N procedural shapes (boxes, plates, L/T blocks, frusta, bent capsules,
cups, bowls; ``models.shape_completion.shapes``) from generator seed ``--procedural-seed``,
which no object set shares. See ``models/shape_completion/README.md``.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np
from tqdm import tqdm

from models.shape_completion import VoxelGridConfig, object_samples, save_samples
from models.shape_completion.dataset import mesh_samples
from models.shape_completion.shapes import SHAPE_KINDS, procedural_shape
from objects import load_manifest
from trial.cli import run_app, summary

_log = logging.getLogger("make_completion_data")


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument("--objects", type=Path, default=Path("data/objects"))
    parser.add_argument("--split", choices=("train", "val", "test"), default="train")
    parser.add_argument("--sets", default="ycb,egad,primitives")
    parser.add_argument("--views", type=int, default=24, help="views per object")
    parser.add_argument("--out", type=Path, default=None, help="npz (default data/completion/)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--procedural", type=int, default=0,
                        help="procedural shapes to add (flat-faced, thin, concave kinds)")
    parser.add_argument("--procedural-seed", type=int, default=1000)
    return parser.parse_args(argv)


def _job(args: tuple) -> tuple[np.ndarray, np.ndarray]:
    source, views, seed = args
    if isinstance(source, tuple):  # (kind, generator seed, index) of a procedural shape
        kind, shape_seed, index = source
        return mesh_samples(procedural_shape(kind, shape_seed, index), views, seed,
                            label=f"{kind}_{index}")
    return object_samples(source, views, seed)


def main(argv: list[str] | None = None) -> int:
    args = _parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    sets = {s.strip() for s in args.sets.split(",")}
    records = [r for r in load_manifest(args.objects) if r.split == args.split
               and r.set_name in sets]
    if not records:
        _log.error("no %s objects of sets %s under %s", args.split, sorted(sets), args.objects)
        return 1
    out = args.out or Path("data/completion") / f"{args.split}.npz"
    jobs = [(str(r.obj_path), args.views, args.seed * 100003 + k) for k, r in enumerate(records)]
    names = [f"{r.set_name}/{r.name}" for r in records]
    for k in range(args.procedural):
        kind, index = SHAPE_KINDS[k % len(SHAPE_KINDS)], k // len(SHAPE_KINDS)
        jobs.append(((kind, args.procedural_seed, index), args.views,
                     args.seed * 100003 + len(names)))
        names.append(f"procedural/{kind}_{index:03d}")
    start, inputs, targets, index = time.time(), [], [], []
    with Pool(args.workers) as pool:
        for k, (x, y) in enumerate(tqdm(pool.imap(_job, jobs), total=len(jobs), desc="objects")):
            inputs.append(x), targets.append(y), index.append(np.full(len(x), k))
    save_samples(out, np.concatenate(inputs), np.concatenate(targets), np.concatenate(index),
                 names, VoxelGridConfig(), args.seed)
    _log.info("%d samples of %d objects in %.0f s -> %s", sum(map(len, inputs)), len(records),
              time.time() - start, out)
    return 0


if __name__ == "__main__":
    sys.exit(run_app(main))
