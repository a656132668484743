"""Run the station's close-lift-rotate sequence (every arm motion planned, timed and checked by
the motion planner) on the twin, optionally in Meshcat, or on the cell.

Examples::

    python apps/station_demo.py --meshcat                      # live on http://localhost:7000
    python apps/station_demo.py --record results/station.html  # standalone HTML recording
    python apps/station_demo.py --scenario point_contact --object box_6x6x12 --test
    python apps/station_demo.py --hardware --scenario hardware # the cell (docs/hardware.md)

On the twin the arm is placed with the open hand over the object. On the cell (``--hardware``)
the object must stand where the scenario puts it; the arm moves there from its measured
position, planned (``trial.demo``), the hand closes, and the hand's joints judge each phase.
Ctrl-C or SIGTERM on the cell stops after the current phase with the arm holding (exit 130 or
143).

Exit status 0 when the object stays in the hand, 1 otherwise, 2 on bad input (scenario, object,
port: checked before the twin starts) or a driver that does not answer.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from pathlib import Path

from motion import PlanningModel
from motion.setup import pose_hand_over_object
from station.twin.runner import StationSimulation
from trial import inputs
from trial.cli import run_app, summary
from trial.sequences import close_lift_rotate

_log = logging.getLogger("station_demo")


def _parse(argv):
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument("--scenario", nargs="+", default=["default"], metavar="NAME|FILE",
                        help="a named scenario, or YAML files merged over it in order")
    parser.add_argument("--objects-root", type=Path, default=None,
                        help="where the object sets are (default: the scenario's)")
    parser.add_argument("--object", default=None, help="object name (default: the scenario's)")
    parser.add_argument("--meshcat", action="store_true", help="show live in Meshcat")
    parser.add_argument("--port", type=int, default=None, help="Meshcat port (default 7000+)")
    parser.add_argument("--record", type=Path, default=None,
                        help="save a standalone HTML recording here (implies Meshcat)")
    parser.add_argument("--test", action="store_true", help="quick run: no camera")
    parser.add_argument("--hardware", action="store_true",
                        help="the cell over LCM/CAN (or its stand-ins: --scenario hardware_dryrun)")
    parser.add_argument("--lcm-url", default=None, help="hardware: the Panda driver's LCM URL")
    return parser.parse_args(argv)


def _main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    args = _parse(argv)
    inputs.check_number("--port", args.port, 1, 65535, integer=True)
    if args.record is not None:
        inputs.check_output("--record", args.record)
    scenario = inputs.check_scenario(args.scenario)
    if scenario.object is None:
        raise inputs.InputError(f"scenario {' + '.join(args.scenario)} has no object")
    if args.objects_root is not None:
        scenario.object.root = str(args.objects_root.resolve())
    if args.object:
        inputs.check_object(args.object, scenario.object.set, None,
                            scenario.object.resolved_root())
        scenario.object = dataclasses.replace(scenario.object, name=args.object)
    if args.hardware:
        if args.meshcat or args.record:
            raise inputs.InputError("--meshcat and --record show the twin; not with --hardware")
        return _on_the_cell(scenario, args.lcm_url)
    if args.test:
        scenario.cameras = {}
    meshcat = None
    if args.meshcat or args.record:
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(host="localhost", port=args.port))
        _log.info("Meshcat at %s", meshcat.web_url())
    sim = StationSimulation(scenario, meshcat=meshcat)
    visualizers = _visualizers(sim) if args.record else []
    for visualizer in visualizers:
        visualizer.StartRecording()
    model = PlanningModel.for_scenario(scenario)
    ik = pose_hand_over_object(sim, scenario, model=model)
    if not ik.success:
        _log.error("no IK solution for the pre-grasp pose (%s)", ik.status)
        return 1
    result = close_lift_rotate(sim, model)
    _log.info("%s: phases %s, %.1f s simulated in %.1f s", result.status, result.phases,
              result.sim_time, result.wall_time)
    if args.record:
        for visualizer in visualizers:
            visualizer.StopRecording()
            visualizer.PublishRecording()
        args.record.parent.mkdir(parents=True, exist_ok=True)
        args.record.write_text(meshcat.StaticHtml())
        _log.info("recording written to %s", args.record)
    return 0 if result.success else 1


def _on_the_cell(scenario, lcm_url) -> int:
    from station.hardware.connect import connect_hardware, lcm_url_of
    from trial.demo import GripJudge, hover_over_object
    from trial.stop import TrialAborted, exit_code, stop_on_signals

    lcm_url_of(scenario, lcm_url)  # a bad URL before connecting
    model = PlanningModel.for_scenario(scenario)
    runner = connect_hardware(scenario, lcm_url, hand=True)
    with stop_on_signals() as stop:
        try:
            hover = hover_over_object(runner, scenario, model)
            if not hover.success:
                _log.error("hand not brought over the object: %s", hover.status)
                return exit_code(stop) or 1
            stop.check("over the object, before closing")
            judge = GripJudge(runner, stop)
            result = close_lift_rotate(runner, model, judge=judge)
        except TrialAborted as aborted:
            _log.error("%s; the arm holds", aborted)
            return exit_code(stop)
        finally:
            runner.close()
    verdict = judge.result()
    _log.info("%s: phases %s; judge: %s", result.status, result.phases, verdict.status)
    print(f"{'held' if result.success and verdict.success else 'not held'}: {result.status}; "
          f"judge (hand): {verdict.status}")
    return 0 if result.success and verdict.success else 1


def _visualizers(sim):
    from pydrake.geometry import MeshcatVisualizer
    return [s for s in sim.station.GetSystems() if isinstance(s, MeshcatVisualizer)]


def main(argv=None) -> int:
    """The program: its exit status (see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
