"""The two calibration procedures end to end, on any ``station.protocols.StationRunner``
(``StationSimulation``; the hardware runner, not built yet, will implement the same):

- :func:`run_board_extrinsics`: one image of the board at its known pose ``scenario.board.X_WB``.
- :func:`run_eye_to_hand`: N robot poses with the board held by the hand.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from calibration.collect import CollectionConfig, collect_hand_eye_samples
from calibration.detection import BoardDetectionConfig
from calibration.extrinsics import ExtrinsicsResult, camera_pose_from_board
from calibration.hand_eye import HandEyeConfig, HandEyeResult, HandEyeSample, solve_eye_to_hand
from calibration.intrinsics import CameraIntrinsics
from calibration.twin import HeldBoardMount
from calibration.views import ViewPlanConfig, plan_board_views
from cell.board import DEFAULT_BOARD, CharucoBoardSpec
from motion import PlanningModel
from station.camera_pose import configured_camera_pose
from station.protocols import StationRunner

__all__ = ["EyeToHandConfig", "EyeToHandRun", "configured_camera_pose", "run_board_extrinsics",
           "run_eye_to_hand"]


@dataclass(frozen=True)
class EyeToHandConfig:
    n_poses: int = 12
    """Robot poses visited [-]."""
    seed: int = 0
    """Seed of the view sampling."""
    mount: HeldBoardMount = field(default_factory=HeldBoardMount)
    """Nominal board mount on the hand (only used to plan views)."""
    views: ViewPlanConfig = field(default_factory=ViewPlanConfig)
    collection: CollectionConfig = field(default_factory=CollectionConfig)
    detection: BoardDetectionConfig = field(default_factory=BoardDetectionConfig)
    hand_eye: HandEyeConfig = field(default_factory=HandEyeConfig)


@dataclass(frozen=True)
class EyeToHandRun:
    """result: the calibration; X_WA: robot base in world; X_WC: calibrated camera in world;
    samples: every visited pose (skipped ones flagged)."""

    result: HandEyeResult
    X_WA: RigidTransform
    X_WC: RigidTransform
    samples: list[HandEyeSample]


def run_board_extrinsics(station: StationRunner, scenario, camera: str = "camera0",
                         spec: CharucoBoardSpec = DEFAULT_BOARD,
                         detection: BoardDetectionConfig = BoardDetectionConfig(),
                         frame_period: float = 0.1) -> ExtrinsicsResult:
    """X_WC from the board lying at ``scenario.board.X_WB``; raises BoardNotVisibleError. The
    intrinsics are the camera's own (its ``camera_info`` port: the device's on hardware)."""
    station.advance(frame_period)
    intrinsics = CameraIntrinsics.from_camera_info(station.read(f"{camera}.camera_info"))
    X_WB = scenario.board.X_WB.GetDeterministicValue()
    return camera_pose_from_board(station.read(f"{camera}.rgb_image"), intrinsics, X_WB, spec,
                                  detection)


def run_eye_to_hand(station: StationRunner, plant, scenario,
                    move_to: Callable[[np.ndarray], object],
                    config: EyeToHandConfig = EyeToHandConfig(),
                    spec: CharucoBoardSpec = DEFAULT_BOARD,
                    model: PlanningModel | None = None) -> EyeToHandRun:
    """Plan collision-free views around the scenario's nominal camera pose (``model``: the
    planning model of the scenario, board held; default built from its directives), visit them
    with ``move_to`` (e.g. :class:`calibration.motion.PlannedMover`), detect the board and
    solve eye-to-hand. Raises HandEyeError with too few usable poses."""
    camera = scenario.cameras[config.collection.camera]
    intrinsics = CameraIntrinsics.from_camera_info(
        station.read(f"{config.collection.camera}.camera_info"))  # the device's on hardware
    X_WC_nominal = configured_camera_pose(plant, camera)
    model = model or PlanningModel(scenario.directives)
    targets = plan_board_views(model, X_WC_nominal, config.mount.X_PB, config.n_poses,
                               np.random.default_rng(config.seed), spec, config.views)
    samples = collect_hand_eye_samples(station, plant, targets, move_to, intrinsics, spec,
                                       config.detection, config.collection)
    result = solve_eye_to_hand(samples, intrinsics, config.hand_eye)
    X_WA = plant.GetFrameByName(config.collection.base_frame).CalcPoseInWorld(
        plant.CreateDefaultContext())
    return EyeToHandRun(result, X_WA, X_WA @ result.X_AC, samples)
