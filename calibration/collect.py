"""Robot poses and images collected through the station's ports, identical on the twin and on
hardware: the arm is moved by a caller-supplied ``move_to(q)`` (e.g.
``calibration.motion.PlannedMover``: planned, checked, streamed to ``panda.position``), then
``panda.position_measured`` and ``<camera>.rgb_image`` are read; the gripper pose is forward
kinematics of the measured joints through the plant (``CalcRelativeTransform``). No ``sim.*``
port is read."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from calibration.detection import BoardDetectionConfig, detect_board_pose
from calibration.hand_eye import HandEyeSample
from calibration.intrinsics import CameraIntrinsics
from cell.board import DEFAULT_BOARD, CharucoBoardSpec
from cell.panda import PANDA_BASE_FRAME, PANDA_FLANGE_FRAME, PANDA_MODEL

__all__ = ["CollectionConfig", "collect_hand_eye_samples", "gripper_pose"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CollectionConfig:
    camera: str = "camera0"
    """Port prefix of the calibrated camera."""
    arm_instance: str = PANDA_MODEL
    base_frame: str = PANDA_BASE_FRAME
    """Robot base frame A (the world origin of the station)."""
    gripper_frame: str = PANDA_FLANGE_FRAME
    """Gripper frame G the board is rigidly attached to (the flange; pure arm kinematics)."""
    settle_time: float = 0.5
    """[s] waited after each move before the stillness check."""
    frame_period: float = 0.1
    """[s] waited between the two joint readings bracketing the image (>= one camera period, so
    the image read is taken between them)."""
    still_tolerance: float = 2e-4
    """[rad] largest joint change between the two readings for the arm to count as still."""


def gripper_pose(plant, q_arm, config: CollectionConfig = CollectionConfig()) -> RigidTransform:
    """X_AG by forward kinematics of arm positions ``q_arm`` [rad] (other joints default)."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, plant.GetModelInstanceByName(config.arm_instance),
                       np.asarray(q_arm, dtype=float))
    return plant.CalcRelativeTransform(context, plant.GetFrameByName(config.base_frame),
                                       plant.GetFrameByName(config.gripper_frame))


def collect_hand_eye_samples(station, plant, joint_targets: Sequence[np.ndarray],
                             move_to: Callable[[np.ndarray], object],
                             intrinsics: CameraIntrinsics,
                             spec: CharucoBoardSpec = DEFAULT_BOARD,
                             detection: BoardDetectionConfig = BoardDetectionConfig(),
                             config: CollectionConfig = CollectionConfig()) -> list[HandEyeSample]:
    """Visit ``joint_targets`` and return one sample per target (failed detections and poses
    where the arm was still moving are included, flagged; the solver skips them).

    ``station`` needs ``read(port_name)`` and ``advance(seconds)`` (``StationSimulation``; the
    hardware runner offers the same). ``move_to(q)`` may return an object with ``success`` and
    ``status``; an unsuccessful move is logged and the pose is still measured as reached.
    """
    samples = []
    for k, q_target in enumerate(joint_targets):
        moved = move_to(np.asarray(q_target, dtype=float))
        if moved is not None and not getattr(moved, "success", True):
            _log.warning("pose %d: move %s; using the measured joints", k, moved.status)
        station.advance(config.settle_time)
        q_before = np.array(station.read("panda.position_measured"))
        station.advance(config.frame_period)
        q = np.array(station.read("panda.position_measured"))
        board = detect_board_pose(station.read(f"{config.camera}.rgb_image"), intrinsics, spec,
                                  detection)
        still = float(np.abs(q - q_before).max()) <= config.still_tolerance
        _log.info("pose %d: board %s (%d corners, %.2f px)%s", k, board.status, board.n_corners,
                  board.reprojection_error_px, "" if still else ", arm still moving: skipped")
        samples.append(HandEyeSample(gripper_pose(plant, q, config), board, q, still))
    return samples
