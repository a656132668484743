"""Run the simulated station's close-lift-rotate sequence (every arm motion planned, timed and
checked by the motion planner), optionally in Meshcat.

Examples::

    python apps/station_demo.py --meshcat                      # live on http://localhost:7000
    python apps/station_demo.py --record results/station.html  # standalone HTML recording
    python apps/station_demo.py --scenario point_contact --object box_6x6x12 --test

Exit status 0 when the object stays in the hand, 1 otherwise, 2 on a bad scenario/object.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from objects.errors import ObjectsError
from planner.motion import PlanningModel
from planner.motion.setup import pose_hand_over_object
from station.errors import StationError
from station.runner import StationSimulation
from station.scenario import load_scenario
from trial.sequences import close_lift_rotate

_log = logging.getLogger("station_demo")


def _parse(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="default", help="named scenario")
    parser.add_argument("--object", default=None, help="object name (default: the scenario's)")
    parser.add_argument("--meshcat", action="store_true", help="show live in Meshcat")
    parser.add_argument("--port", type=int, default=None, help="Meshcat port (default 7000+)")
    parser.add_argument("--record", type=Path, default=None,
                        help="save a standalone HTML recording here (implies Meshcat)")
    parser.add_argument("--test", action="store_true", help="quick run: no camera")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    args = _parse(argv)
    try:
        scenario = load_scenario(args.scenario)
        if args.object:
            scenario.object.name = args.object
        if args.test:
            scenario.cameras = {}
        meshcat = None
        if args.meshcat or args.record:
            from pydrake.geometry import Meshcat, MeshcatParams
            meshcat = Meshcat(MeshcatParams(host="localhost", port=args.port))
            _log.info("Meshcat at %s", meshcat.web_url())
        sim = StationSimulation(scenario, meshcat=meshcat)
    except (StationError, ObjectsError) as error:
        _log.error("%s", error)
        return 2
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


def _visualizers(sim):
    from pydrake.geometry import MeshcatVisualizer
    return [s for s in sim.station.GetSystems() if isinstance(s, MeshcatVisualizer)]


if __name__ == "__main__":
    sys.exit(main())
