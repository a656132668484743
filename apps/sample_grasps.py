"""Sample grasps of one object with a grasp source on views rendered in the twin.

    .venv/bin/python apps/sample_grasps.py --source multifingan --object 011_banana --set ycb \
        --views 5 --grasps 110 --seed 0 --out results/grasps/banana_mf.json
    .venv/bin/python apps/sample_grasps.py --source sa --object box_5x5x5 --out g.json
    .venv/bin/python apps/sample_grasps.py --source sa --object my_part.stl --scale 0.001 \
        --out g.json

The object (a name of ``--set``, or a mesh file of your own as ``apps/run_grasp_trial.py``
takes it: ``--scale``, ``--repair``) is placed at random resting poses on the twin's table and
seen by its D435 from random viewpoints; each view goes through the trial's segmentation and
shape completion. The trial's own grasp source (``grasp_data.sampling``: the registry, given the
view's crop, its table plane and the completed mesh as in a trial) then samples with its
options (``trial.grasp_sources.arguments``): ``multifingan`` ``--grasps`` per view (default 110
here; its checkpoint: ``--checkpoint``), ``sa`` the annealing baseline once, on the first view
(``--sa-iterations``, default its full schedule). The grasps are written in the project's grasp
JSON, in the object's true frame, with per-stage timings in the file's metadata;
``apps/evaluate_grasps.py`` scores them.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np

from grasp_data.config import RenderedViewConfig
from grasp_data.errors import GraspDataError
from grasp_data.sampling import ViewSampler
from grasp_data.views import render_view
from trial import inputs
from trial.cli import run_app, summary
from trial.grasp_sources import grasp_source_names
from trial.grasp_sources.arguments import (
    add_source_options,
    check_source_options,
    source_spec_from_args,
)

_log = logging.getLogger("sample_grasps")

SOURCE_DEFAULTS = {"--grasps": 110}
"""This program's defaults of source options: the paper's 110 grasps per view."""


def _parse(argv):
    p = argparse.ArgumentParser(description=summary(__doc__))
    p.add_argument("--source", required=True, choices=grasp_source_names())
    p.add_argument("--object", required=True,
                   help="object name in --set, or a mesh file of your own (.obj/.stl/.ply/.off, "
                        "metres)")
    p.add_argument("--scale", type=float, default=None,
                   help="with a mesh file: factor to metres (0.001 for millimetres; default 1)")
    p.add_argument("--repair", action="store_true",
                   help="with a mesh file: repair it when it is not watertight")
    p.add_argument("--set", default="primitives", choices=("primitives", "ycb", "egad"))
    p.add_argument("--objects-root", type=Path, default=Path("data/objects"))
    p.add_argument("--views", type=int, default=5)
    add_source_options(p, defaults=SOURCE_DEFAULTS)
    p.add_argument("--completion-checkpoint", type=Path, default=None,
                   help="shape-completion checkpoint (default: the committed one)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True)
    return p.parse_args(argv)


def _main(argv=None) -> int:
    args = _parse(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    inputs.check_number("--views", args.views, 1, integer=True)
    spec = source_spec_from_args(args.source, args, defaults=SOURCE_DEFAULTS)
    own_mesh = inputs.check_mesh_options(args.object, args.scale, None, args.repair)
    inputs.check_output("--out", args.out)
    if own_mesh:
        inputs.check_user_mesh(args.object, args.scale or 1.0, args.repair)
    else:
        inputs.check_object(args.object, args.set, None, args.objects_root)
    check_source_options(spec)  # loads a checkpoint: a bad one stops here
    completer = inputs.check_completion(None, args.completion_checkpoint)
    from station.scenario import ObjectConfig, Scenario
    from trial.perception_stage import true_object_mesh
    from trial.setup import ObjectChoice, choose_object, with_user_mesh
    rng = np.random.default_rng(args.seed)
    base = Scenario()
    if own_mesh:
        base.object = ObjectConfig()
        base = with_user_mesh(base, args.object, args.scale, None, args.repair)
        choice = ObjectChoice(base.object.set, base.object.name, None)
    else:
        choice = choose_object(args.object, args.set, None, args.objects_root, rng)
        base.object = ObjectConfig(set=choice.set, name=choice.name,
                                   root=str(args.objects_root))
    true_mesh = true_object_mesh(base.object)
    start = time.perf_counter()
    views = [render_view(base, choice, completer, rng, RenderedViewConfig(count=args.views))
             for _ in range(args.views)]
    t_views = time.perf_counter() - start
    result = ViewSampler(spec, base.contact.mu_grasp).sample(views, args.seed)
    from planner.grasp_io import Grasp, GraspSet, save_grasps
    grasps = [Grasp(result.X_OH[i], result.q_pregrasp[i], None, {},
                    [], {"view": int(result.view[i])}) for i in range(len(result))]
    timings = {"views": t_views, **result.timings}
    meta = {**result.metadata, "timings_s": timings, "views_ok": sum(v.ok for v in views),
            "views_status": [v.status for v in views], "seed": args.seed,
            "object_extents_m": np.round(true_mesh.extents, 4).tolist(),
            "frame": "the object's true frame O (the mesh's own frame)"}
    save_grasps(args.out, GraspSet(grasps, {"name": choice.name, "set": choice.set},
                                   args.source, meta))
    print(f"{len(grasps)} grasps from {meta['views_ok']}/{len(views)} views -> {args.out}; "
          + ", ".join(f"{k} {v:.3f} s" for k, v in timings.items()))
    return 0


def main(argv=None) -> int:
    """The program: its exit status (0 done, 2 bad input: see the module docstring)."""
    return run_app(_main, argv, errors=(GraspDataError,))


if __name__ == "__main__":
    sys.exit(main())
