"""Run grasp trials on the simulated station and log them (the project's main job).

Each trial: capture -> segment -> complete -> grasp source -> evaluate and rank -> plan ->
execute (approach, close, lift, return, rotate +-90 deg) -> judge -> log.

Examples::

    python apps/run_grasp_trial.py                                   # one trial, defaults
    python apps/run_grasp_trial.py --object random --set ycb --split test --trials 20 --seed 0
    python apps/run_grasp_trial.py --object box_6x6x12 --record results/trial.html
    python apps/run_grasp_trial.py --oracle-perception --artifacts results/artifacts

Exit status: 0 when every trial ran to a verdict (success or a failing stage: see the summary),
2 on bad input (unknown scenario, object, set, source), 3 with ``--hardware`` (not built yet).
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from models.errors import ModelsError
from objects.errors import ObjectsError
from objects.user import is_mesh_path
from station.errors import StationError
from trial.errors import TrialError

_log = logging.getLogger("run_grasp_trial")
DEFAULT_LOG = Path("results/trials.sqlite")


def _parse(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--sim", action="store_true", default=True,
                      help="run on the simulated twin (default)")
    mode.add_argument("--hardware", action="store_true", help="run on the real cell (not built)")
    p.add_argument("--scenario", default="default", help="named scenario (default: default)")
    p.add_argument("--object", default=None,
                   help="object name, 'random' (drawn from --set/--split per trial), or a mesh "
                        "file of your own (.obj/.stl/.ply/.off, metres); default: the "
                        "scenario's object")
    p.add_argument("--scale", type=float, default=1.0,
                   help="with a mesh file: factor to metres (0.001 for millimetres)")
    p.add_argument("--density", type=float, default=None,
                   help="with a mesh file: density [kg/m^3] of its mass (default 800)")
    p.add_argument("--repair", action="store_true",
                   help="with a mesh file: repair it when it is not watertight")
    p.add_argument("--set", default="primitives", choices=("primitives", "ycb", "egad"))
    p.add_argument("--split", default=None, choices=("train", "val", "test"))
    p.add_argument("--pose", choices=("scenario", "random"), default=None,
                   help="object pose: the scenario's, or a seeded random upright pose "
                        "(default: random when --object is given)")
    p.add_argument("--grasp-source", default="sa",
                   help="a registered grasp source: sa (the annealing baseline) or multifingan")
    p.add_argument("--checkpoint", default=None,
                   help="Multi-FinGAN checkpoint of the multifingan source (default: "
                        "models/checkpoints/multifingan.pt)")
    p.add_argument("--grasps", type=int, default=None,
                   help="grasps the multifingan source samples per trial (default 550)")
    p.add_argument("--sa-steps", type=int, default=None,
                   help="annealing iterations of the sa source (default: GraspIt!'s full "
                        "schedule, 40000)")
    p.add_argument("--trials", type=int, default=1)
    p.add_argument("--seed", type=int, default=0, help="trial k uses seed + k")
    p.add_argument("--log", type=Path, default=DEFAULT_LOG, help="SQLite trial log")
    p.add_argument("--artifacts", type=Path, default=None,
                   help="keep per trial: frame, mask, completed mesh, candidates, plan, "
                        "Meshcat recording")
    p.add_argument("--meshcat", action="store_true", help="show live in Meshcat")
    p.add_argument("--record", type=Path, default=None,
                   help="standalone Meshcat HTML recording (trial k>0 gets suffix _k)")
    p.add_argument("--completion", default=None,
                   help="shape completion: network, convex_hull or mirror (default: the one "
                        "bench_completion chose, models.shape_completion.DEFAULT_COMPLETION)")
    p.add_argument("--oracle-perception", action="store_true",
                   help="use the twin's true mesh and pose (debugging only; logged as such)")
    p.add_argument("--verbose", action="store_true", help="log every library message")
    return p.parse_args(argv)


def _logging(verbose: bool) -> None:
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
                        datefmt="%H:%M:%S")
    for name in ("run_grasp_trial", "trial", "planner.annealing"):
        logging.getLogger(name).setLevel(logging.INFO)


def _meshcat(args):
    if not (args.meshcat or args.record or args.artifacts):
        return None
    from pydrake.geometry import Meshcat
    meshcat = Meshcat()
    _log.info("Meshcat at %s", meshcat.web_url())
    return meshcat


def _line(outcome) -> str:
    trial_id, choice, result, wall = (outcome.trial_id, outcome.choice, outcome.result,
                                      outcome.wall_time)
    record = result.record
    verdict = "SUCCESS" if result.success else f"FAIL at {result.failed_stage}: {result.reason}"
    mode = " [oracle perception]" if record.oracle_perception else ""
    grasp = ""
    if record.epsilon is not None:
        closure = "force closure" if record.force_closure else "no force closure"
        volume = (record.interpenetration or 0.0) * 1e6
        grasp = f"; grasp eps {record.epsilon:.3g}, {closure}, interpenetration {volume:.2f} cm^3"
    return (f"trial {trial_id}: {choice.set}/{choice.name}{mode} {verdict}{grasp} "
            f"(mu {record.mu:.2f}, {record.num_candidates} candidates, {wall:.0f} s)")


def _with_own_mesh(scenario, args):
    """The scenario holding the user's mesh (built and cached as an object of set ``user``)."""
    import dataclasses

    from objects import DEFAULT_DENSITY
    from objects.user import DEFAULT_USER_ROOT, UserMeshConfig, user_object

    density = DEFAULT_DENSITY if args.density is None else args.density
    record = user_object(args.object, DEFAULT_USER_ROOT,
                         UserMeshConfig(scale=args.scale, density=density, repair=args.repair))
    _log.info("own object %s: %.3f kg, extents %s m", record.name, record.mass,
              record.extents.round(3).tolist())
    obj = dataclasses.replace(scenario.object, set="user", name=record.name,
                              root=str(DEFAULT_USER_ROOT.resolve()), density=density)
    return dataclasses.replace(scenario, object=obj)


def main(argv=None) -> int:
    args = _parse(argv)
    _logging(args.verbose)
    if args.hardware:
        _log.error("--hardware: the hardware interface (Panda over LCM, BH8-282 over CAN, "
                   "RealSense) is not built yet; run with --sim (the default)")
        return 3
    if args.trials < 1:
        _log.error("--trials must be >= 1")
        return 2
    from station.scenario import load_scenario
    from trial.grasp_sources import make_grasp_source
    from trial.log import TrialLog
    from trial.run import TrialConfig
    from trial.series import SeriesConfig, run_series
    from trial.stats import wilson_interval

    random_pose = None if args.pose is None else args.pose == "random"
    own_mesh = args.object is not None and is_mesh_path(args.object)
    if own_mesh:
        random_pose = True if random_pose is None else random_pose  # rest it on the table
    config = SeriesConfig(args.scenario, None if own_mesh else args.object, args.set,
                          args.split, random_pose,
                          args.trials, args.seed,
                          TrialConfig(grasp_source=args.grasp_source, sa_steps=args.sa_steps,
                                      oracle_perception=args.oracle_perception,
                                      checkpoint=args.checkpoint, grasps=args.grasps),
                          args.record, args.artifacts)
    try:
        base = load_scenario(args.scenario)
        if base.object is None:
            raise StationError(f"scenario {args.scenario!r} has no object to grasp")
        if own_mesh:
            base = _with_own_mesh(base, args)
        # Fail early on an unknown source or an unreadable checkpoint.
        make_grasp_source(args.grasp_source, checkpoint=args.checkpoint, grasps=args.grasps)
        completer = None
        if not args.oracle_perception:
            from models.shape_completion import DEFAULT_COMPLETION, make_completer
            completer = make_completer(args.completion or DEFAULT_COMPLETION)
        meshcat = _meshcat(args)
        results = []
        with TrialLog(args.log) as log:
            for outcome in run_series(base, config, log, completer, meshcat):
                results.append(outcome.result.success)
                print(_line(outcome), flush=True)
    except (StationError, ObjectsError, TrialError, ModelsError) as error:
        _log.error("%s", error)
        return 2
    n, s = len(results), int(sum(results))
    low, high = wilson_interval(s, n)
    print(f"success {s}/{n} = {s / n:.0%} (Wilson 95% [{low:.0%}, {high:.0%}]); "
          f"log: {args.log}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
