"""Run grasp trials on the simulated station and log them (the project's main job).

Each trial: capture -> segment -> complete -> grasp source -> evaluate and rank -> plan ->
execute (approach, close, lift, return, rotate +-90 deg) -> judge -> log.

Examples::

    python apps/run_grasp_trial.py                                   # one trial, defaults
    python apps/run_grasp_trial.py --object random --set ycb --split test --trials 20 --seed 0
    python apps/run_grasp_trial.py --object box_6x6x12 --record results/trial.html
    python apps/run_grasp_trial.py --oracle-perception --artifacts results/artifacts
    python apps/run_grasp_trial.py --scenario default results/calibration/camera_pose.scenario.yaml

Every input is checked before a model loads or the twin starts (``trial.inputs``). Ctrl-C or
SIGTERM ends the current step (the arm holds), logs the trial as aborted, prints the summary so
far; ``--resume`` then runs the rest of the same series.

On the cell (``--hardware``, e.g. ``--scenario hardware``): the Panda over LCM, the BH8-282 over
CAN, the RealSense (``--camera-serial``, or ``--recording FILE.db3`` for a dry run); the object
is whatever lies on the table (``--object NAME`` only names it in the log); the judge reads the
hand's joints (``--judge hand``) or asks the operator (``--judge operator``). A dry run on this
machine: ``apps/panda_lcm_sim.py``, ``apps/barrett_can_sim.py``, a recording of the twin's view
(``apps/record_twin_view.py``) and ``--scenario hardware_dryrun``.

Exit status: 0 when every trial ran to a verdict (success or a failing stage: see the summary),
1 when the cell stopped a trial on hardware (the arm's watchdog, a driver that stopped
answering: that trial is logged and the series ends), 2 on bad input or a driver that does not
answer at the start (nothing is logged), 130 / 143 when stopped by SIGINT / SIGTERM.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from pathlib import Path

from trial import inputs
from trial.cli import run_app, summary
from trial.grasp_sources import grasp_source_names, grasp_source_type
from trial.grasp_sources.arguments import (
    add_source_options,
    check_source_options,
    source_spec_from_args,
)

_log = logging.getLogger("run_grasp_trial")
DEFAULT_LOG = Path("results/trials.sqlite")


def _parse(argv):
    p = argparse.ArgumentParser(description=summary(__doc__))
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--sim", action="store_true", default=True,
                      help="run on the simulated twin (default)")
    mode.add_argument("--hardware", action="store_true",
                      help="run on the real cell (or its stand-ins: --scenario hardware_dryrun)")
    p.add_argument("--lcm-url", default=None,
                   help="hardware: the Panda driver's LCM URL (default: the scenario's bus)")
    p.add_argument("--camera-serial", default=None,
                   help="hardware: the D435's serial (default: the scenario's realsense entry, "
                        "else the only one connected)")
    p.add_argument("--recording", type=Path, default=None,
                   help="hardware: play this RealSense .db3 instead of a camera (dry runs; "
                        "default: the scenario's realsense entry)")
    p.add_argument("--judge", choices=("hand", "operator"), default=None,
                   help="hardware: the hand's joint state (default), or ask y/n at the terminal")
    p.add_argument("--scenario", nargs="+", default=["default"], metavar="NAME|FILE",
                   help="a named scenario, or YAML files of your own merged over it in order "
                        "(e.g. default results/calibration/camera_pose.scenario.yaml); "
                        "FILE:NAME picks a scenario from a file of several (default: default)")
    p.add_argument("--objects-root", type=Path, default=None,
                   help="where the object sets are (default: the scenario's, data/objects)")
    p.add_argument("--object", default=None,
                   help="object name, 'random' (drawn from --set/--split per trial), or a mesh "
                        "file of your own (.obj/.stl/.ply/.off, metres); default: the "
                        "scenario's object")
    p.add_argument("--scale", type=float, default=None,
                   help="with a mesh file: factor to metres (0.001 for millimetres; default 1)")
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
                   help=f"a registered grasp source: {', '.join(grasp_source_names())} "
                        "(default: sa, the annealing baseline); each source's options follow")
    add_source_options(p)
    p.add_argument("--completion-checkpoint", default=None,
                   help="checkpoint of the network shape completion (default: the committed "
                        "models/checkpoints/shape_completion.pt)")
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
    p.add_argument("--resume", action="store_true",
                   help="skip the trials of this same series (same options but --trials) that "
                        "the log already holds; aborted ones run again")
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
    from trial.stop import ABORTED_STAGE

    trial_id, choice, result, wall = (outcome.trial_id, outcome.choice, outcome.result,
                                      outcome.wall_time)
    record = result.record
    if result.success:
        verdict = "SUCCESS"
    elif result.failed_stage == ABORTED_STAGE:  # no verdict on the grasp
        verdict = f"ABORTED: {result.reason}"
    else:
        verdict = f"FAIL at {result.failed_stage}: {result.reason}"
    mode = " [oracle perception]" if record.oracle_perception else ""
    grasp = ""
    if record.epsilon is not None:
        closure = "force closure" if record.force_closure else "no force closure"
        volume = (record.interpenetration or 0.0) * 1e6
        grasp = f"; grasp eps {record.epsilon:.3g}, {closure}, interpenetration {volume:.2f} cm^3"
    over = ((record.extra or {}).get("plan") or {}).get("passed_over")
    if over and (over["rank"] > 0 or over["force_closure_below_table"]):
        from trial.evaluation import passed_over_text
        grasp += f"; {passed_over_text(over)}"
    return (f"trial {trial_id}: {choice.set}/{choice.name}{mode} {verdict}{grasp} "
            f"(mu {record.mu:.2f}, {record.num_candidates} candidates, {wall:.0f} s)")


def _checked(args):
    """Every input checked, nothing loaded but what the checks must read; InputError else.
    Returns the scenario, whether the object is a mesh file of the user's, the completer and
    the grasp source's spec."""
    inputs.check_number("--trials", args.trials, 1, integer=True)
    spec = source_spec_from_args(args.grasp_source, args)  # its options only, in range
    own_mesh = inputs.check_mesh_options(args.object, args.scale, args.density, args.repair)
    # Options of the other mode: an error, not ignored.
    cell_only = (("--lcm-url", args.lcm_url is not None),
                 ("--camera-serial", args.camera_serial is not None),
                 ("--recording", args.recording is not None), ("--judge", args.judge is not None))
    twin_only = (("--record", args.record is not None), ("--meshcat", args.meshcat),
                 ("--pose", args.pose is not None),
                 ("--objects-root", args.objects_root is not None))
    for option, given in (twin_only if args.hardware else cell_only):
        if given:
            other = "the twin (without --hardware)" if args.hardware else "--hardware"
            raise inputs.InputError(f"{option} is for {other}; it does not apply to this run")
    if args.hardware:
        if args.oracle_perception:
            raise inputs.InputError("--oracle-perception reads the twin's ground truth, which "
                                    "the cell has not")
        if own_mesh:
            raise inputs.InputError("--hardware grasps what lies on the table; --object only "
                                    "names it in the log (a name, not a mesh file)")
        if args.recording is not None and not args.recording.is_file():
            raise inputs.InputError(f"--recording {args.recording} does not exist")
        if args.log is not None:
            inputs.check_output("--log", args.log)
        from station.errors import StationError
        from station.hardware.connect import lcm_url_of
        scenario = inputs.check_scenario(args.scenario, camera="camera0")
        try:
            lcm_url_of(scenario, args.lcm_url)
        except StationError as error:
            raise inputs.InputError(str(error)) from error
        check_source_options(spec)
        completer = inputs.check_completion(args.completion, args.completion_checkpoint)
        return scenario, False, completer, spec
    if args.oracle_perception and spec.kind.needs_view:
        blind = " or ".join(n for n in grasp_source_names() if not grasp_source_type(n).needs_view)
        raise inputs.InputError(f"--oracle-perception gives no camera view, which the "
                                f"{spec.name} source needs; use --grasp-source {blind}")
    for option, path in (("--log", args.log), ("--record", args.record)):
        if path is not None:
            inputs.check_output(option, path)
    scenario = inputs.check_scenario(args.scenario, camera=None if args.oracle_perception
                                     else "camera0")
    if scenario.object is None:
        raise inputs.InputError(f"scenario {' + '.join(args.scenario)} has no object to grasp")
    if args.objects_root is not None:
        if not args.objects_root.is_dir():
            raise inputs.InputError(f"--objects-root {args.objects_root} is not a directory")
        scenario = dataclasses.replace(scenario, object=dataclasses.replace(
            scenario.object, root=str(args.objects_root.resolve())))
    if own_mesh:
        inputs.check_user_mesh(args.object, args.scale or 1.0, args.repair)
    elif args.object is not None:
        inputs.check_object(args.object, args.set, args.split, scenario.object.resolved_root())
    elif scenario.object.set not in ("primitives", "user"):
        inputs.check_object(scenario.object.name, scenario.object.set, None,
                            scenario.object.resolved_root())
    check_source_options(spec)
    completer = None if args.oracle_perception else \
        inputs.check_completion(args.completion, args.completion_checkpoint)
    return scenario, own_mesh, completer, spec


def _main(argv=None) -> int:
    args = _parse(argv)
    _logging(args.verbose)
    from trial.run import TrialConfig
    from trial.series import SeriesConfig
    from trial.setup import with_user_mesh

    base, own_mesh, completer, spec = _checked(args)
    trial = TrialConfig(spec, oracle_perception=args.oracle_perception)
    name = " + ".join(args.scenario)
    if args.hardware:  # the object is what lies on the table, named in the log by --object
        config = SeriesConfig(name, args.object, "hardware", None, False, args.trials,
                              args.seed, trial, None, args.artifacts, resume=args.resume)
        return _run_hardware(args, base, completer, config)
    random_pose = None if args.pose is None else args.pose == "random"
    if own_mesh:
        random_pose = True if random_pose is None else random_pose  # rest it on the table
        base = with_user_mesh(base, args.object, args.scale, args.density, args.repair)
    config = SeriesConfig(name, None if own_mesh else args.object, args.set, args.split,
                          random_pose, args.trials, args.seed, trial, args.record,
                          args.artifacts, resume=args.resume)
    return _series(args, base, completer, config, _meshcat(args))


def _series(args, base, completer, config, meshcat=None, cell=None, tag: str = "") -> int:
    """The one series loop, on the twin or with ``cell`` on the cell: each trial's line, the
    summary with its Wilson interval, the exit code (1 when the cell stopped a trial)."""
    from station.errors import CellFaultError
    from trial.log import TrialLog
    from trial.series import finished_trials, run_series
    from trial.stop import ABORTED_STAGE, exit_code, stop_on_signals

    results, aborted = [], 0
    with stop_on_signals() as stop, TrialLog(args.log) as log:
        if args.resume:  # the summary covers the whole series
            done = finished_trials(log, config.key())
            results += [log.trial(i).success for k, i in sorted(done.items()) if k < args.trials]
        try:
            for outcome in run_series(base, config, log, completer, meshcat, stop, cell):
                if outcome.result.failed_stage == ABORTED_STAGE:
                    aborted += 1
                else:
                    results.append(outcome.result.success)
                print(_line(outcome), flush=True)
        except CellFaultError as error:
            print(f"error: {error}", file=sys.stderr)
            return 1
    _summary(results, aborted, stop, args.log, tag)
    return exit_code(stop)


def _summary(results: list[bool], aborted: int, stop, log, tag: str = "") -> None:
    """The series' success rate with its Wilson interval (aborted trials are no verdict)."""
    from trial.stats import wilson_interval

    n, s = len(results), int(sum(results))
    low, high = wilson_interval(s, n)
    rate = f"{s / n:.0%} (Wilson 95% [{low:.0%}, {high:.0%}])" if n else "n/a"
    stopped = f"; stopped by {stop.signal_name}, {aborted} trial aborted" if stop.requested \
        else ""
    print(f"success {s}/{n} = {rate}{tag}{stopped}; log: {log}")


def _run_hardware(args, scenario, completer, config) -> int:
    """Trials on the cell: one connection, the object as it lies, the hand's or the operator's
    judge; each trial logged with ``hardware`` set, resumable, with artifacts if asked."""
    from station.errors import CellFaultError
    from station.hardware.connect import connect_hardware, realsense_of
    from trial.judge import HandJudge, OperatorJudge
    from trial.series import CellStation
    from trial.setup import ObjectChoice

    camera = realsense_of(scenario, "camera0", args.camera_serial, args.recording)
    try:
        runner = connect_hardware(scenario, args.lcm_url, hand=True, camera=camera)
    except CellFaultError as error:  # at the start: the set-up (power, bus), exit 2
        raise inputs.InputError(str(error)) from error
    cell = CellStation(runner, ObjectChoice("hardware", args.object or "unknown", None),
                       lambda: OperatorJudge() if args.judge == "operator" else HandJudge(runner))
    try:
        return _series(args, scenario, completer, config, cell=cell,
                       tag=f" [hardware, judge {args.judge or 'hand'}]")
    finally:
        runner.close()


def main(argv=None) -> int:
    """The program: its exit status (0 done, 2 bad input: see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
