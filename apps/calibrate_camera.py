"""Calibrate the camera's pose X_WC on the simulated twin (default) or the hardware.

Usage (from the repository root):
    .venv/bin/python apps/calibrate_camera.py [--method eye-to-hand|board] [--poses 12]
        [--scenario default] [--camera camera0] [--seed 0] [--out results/calibration]
        [--hardware]

``board``: one image of the board lying at the scenario's ``board.X_WB``. ``eye-to-hand``: the
board held by the hand (on the twin: welded to the palm), N robot poses, each reached by a
collision-checked, Franka-limited motion of the planner streamed to ``panda.position``.
``--hardware``: on the cell (``--scenario hardware``): the board method on the D435 (or a ``.db3``
recording), or eye-to-hand with the board in the hand, the arm over LCM and the hand over CAN;
the intrinsics are the device's. Writes ``<out>/camera_pose.scenario.yaml`` (a scenario
fragment) and ``<out>/report.json`` (reprojection error, per-pose residuals); feed the fragment
to a trial with ``apps/run_grasp_trial.py --scenario default <out>/camera_pose.scenario.yaml``.
Exit code 0 on success, 1 when calibration failed, 2 on bad input (checked before the twin
starts) or a driver that does not answer.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from calibration import (
    CalibrationError,
    EyeToHandConfig,
    PlannedMover,
    camera_scenario_fragment,
    configured_camera_pose,
    extrinsics_report,
    hand_eye_report,
    held_board_scenario,
    run_board_extrinsics,
    run_eye_to_hand,
)
from calibration.hand_eye import HandEyeConfig
from motion import PlanningModel
from station.twin.runner import StationSimulation
from trial import inputs
from trial.cli import run_app, summary

_log = logging.getLogger("apps.calibrate_camera")


def _parse(argv):
    parser = argparse.ArgumentParser(description=summary(__doc__))
    parser.add_argument("--method", choices=("eye-to-hand", "board"), default="eye-to-hand")
    parser.add_argument("--poses", type=int, default=12, help="robot poses (eye-to-hand)")
    parser.add_argument("--scenario", nargs="+", default=["default"], metavar="NAME|FILE",
                        help="a named scenario, or YAML files merged over it in order")
    parser.add_argument("--camera", default="camera0")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("results/calibration"))
    parser.add_argument("--hardware", action="store_true",
                        help="the real cell: the D435 (board) and the arm over LCM with the "
                             "hand holding the board (eye-to-hand)")
    parser.add_argument("--lcm-url", default=None,
                        help="hardware: the Panda driver's LCM URL (default: the scenario's)")
    parser.add_argument("--camera-serial", default=None,
                        help="hardware: the D435 (default: the scenario's realsense entry)")
    parser.add_argument("--recording", type=Path, default=None,
                        help="hardware: a RealSense .db3 instead of the camera (dry runs)")
    return parser.parse_args(argv)


def _calibrate_hardware(args, scenario):
    from station.camera_pose import scenario_camera_pose, scenario_plant
    from station.hardware.connect import CameraStation, connect_hardware, realsense_of

    camera = realsense_of(scenario, args.camera, args.camera_serial, args.recording)
    if args.method == "eye-to-hand":  # the board held by the hand, N planned, checked moves
        held = held_board_scenario(scenario)
        runner = connect_hardware(held, args.lcm_url, hand=True, camera=camera)
        try:
            plant = scenario_plant(held)
            model = PlanningModel.for_scenario(held)
            run = run_eye_to_hand(runner, plant, held, PlannedMover(runner, model),
                                  EyeToHandConfig(n_poses=args.poses, seed=args.seed),
                                  model=model)
        finally:
            runner.close()
        reference = scenario_camera_pose(scenario, args.camera)
        return run.X_WC, hand_eye_report(run.result, run.X_WA, reference)
    station = CameraStation(scenario, camera)
    try:
        result = run_board_extrinsics(station, scenario, args.camera)
    finally:
        station.close()
    reference = scenario_camera_pose(scenario, args.camera)
    return result.X_WC, extrinsics_report(result, reference)


def _calibrate(args, scenario):
    if args.method == "board":
        sim = StationSimulation(scenario)
        result = run_board_extrinsics(sim, scenario, args.camera)
        reference = configured_camera_pose(sim.plant, scenario.cameras[args.camera])
        return result.X_WC, extrinsics_report(result, reference)
    scenario = held_board_scenario(scenario)
    sim = StationSimulation(scenario)
    config = EyeToHandConfig(n_poses=args.poses, seed=args.seed)
    model = PlanningModel.for_scenario(scenario)
    run = run_eye_to_hand(sim, sim.plant, scenario, PlannedMover(sim, model), config, model=model)
    reference = configured_camera_pose(sim.plant, scenario.cameras[args.camera])
    return run.X_WC, hand_eye_report(run.result, run.X_WA, reference)


def _main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    args = _parse(argv)
    if args.method == "eye-to-hand":
        least = max(3, HandEyeConfig().min_poses)
        if args.poses < least:
            raise inputs.InputError(f"--poses {args.poses}: eye-to-hand calibration needs >= "
                                    f"{least} robot poses (12 by default)")
    inputs.check_output("--out", args.out / "report.json")
    scenario = inputs.check_scenario(args.scenario, camera=args.camera)
    if args.hardware:
        if args.recording is not None and not args.recording.is_file():
            raise inputs.InputError(f"--recording {args.recording} does not exist")
    try:
        X_WC, report = (_calibrate_hardware(args, scenario) if args.hardware
                        else _calibrate(args, scenario))
    except CalibrationError as error:
        _log.error("calibration failed: %s", error)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "camera_pose.scenario.yaml").write_text(
        camera_scenario_fragment(scenario.cameras[args.camera], X_WC))
    (args.out / "report.json").write_text(json.dumps(report, indent=2))
    _log.info("X_WC %s; RMS %.3f px; vs. configured pose %.2f mm / %.3f deg; wrote %s",
              report["X_WC"], report["reprojection_rms_px"],
              report.get("error_to_reference_mm", float("nan")),
              report.get("error_to_reference_deg", float("nan")), args.out)
    return 0 if report["success"] else 1


def main(argv=None) -> int:
    """The program: its exit status (see the module docstring)."""
    return run_app(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
