"""Eye-to-hand calibration: a fixed camera C, the board B held by the robot's gripper frame G
(e.g. the flange ``panda_link8``), N robot poses ``X_AG_i`` (A = robot base ``panda_link0``) from
forward kinematics of the measured joints, and N board detections ``X_CB_i``.

Unknowns ``X_CA`` (base in camera) and ``X_GB`` (board on the gripper), related by
``X_CB_i = X_CA X_AG_i X_GB``. The linear solution is OpenCV's
``calibrateRobotWorldHandEye`` with the roles swapped for eye-to-hand (its "camera" is our board,
its "world" our camera: ``A_i = X_BC_i``, ``B_i = X_GA_i`` gives ``X = X_CA``, ``Z = X_BG``); it is
then refined by minimising the reprojection error of every detected corner over all poses
(``scipy.optimize.least_squares``), the maximum-likelihood estimate under pixel noise.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np
from pydrake.math import RigidTransform
from scipy.optimize import least_squares

from calibration.detection import BoardPoseResult
from calibration.errors import HandEyeError
from calibration.intrinsics import CameraIntrinsics
from calibration.poses import pose_error, rigid_from_rvec, rvec_from_rigid

__all__ = ["HandEyeConfig", "HandEyeResult", "HandEyeSample", "PoseResidual", "solve_eye_to_hand"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class HandEyeConfig:
    min_poses: int = 4
    """Fewest robot poses accepted [-] (3 is the mathematical minimum)."""
    min_rotation_spread: float = np.radians(10.0)
    """[rad] largest relative rotation between two poses must reach this (else degenerate)."""
    method: int = cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH
    """Linear solver of ``cv2.calibrateRobotWorldHandEye`` (SHAH or LI)."""
    refine: bool = True
    """Refine by joint reprojection-error minimisation."""
    max_rms_px: float = 2.0
    """Largest RMS reprojection error [px] over all corners of an accepted calibration."""


@dataclass(frozen=True)
class HandEyeSample:
    """One robot pose: X_AG gripper in robot base [m] (from FK of the measured joints), q the
    measured joints [rad], board the detection in that pose's image, still False when the arm
    moved while the image was taken (such samples are skipped)."""

    X_AG: RigidTransform
    board: BoardPoseResult
    q: np.ndarray | None = None
    still: bool = True


@dataclass(frozen=True)
class PoseResidual:
    """Per-pose fit: board pose predicted by the calibration vs. detected (translation [m],
    rotation [rad]) and the RMS reprojection error [px] of the prediction."""

    translation: float
    rotation: float
    rms_px: float


@dataclass(frozen=True)
class HandEyeResult:
    """status: ``ok`` or ``reprojection_error_too_large``. X_AC: camera in robot base, X_GB:
    board on the gripper, rms_px over all corners, residuals per pose, n_poses used."""

    success: bool
    status: str
    X_AC: RigidTransform
    X_GB: RigidTransform
    rms_px: float
    residuals: list[PoseResidual]
    n_poses: int
    X_AC_linear: RigidTransform


def _check_samples(samples, config: HandEyeConfig) -> list[HandEyeSample]:
    good = [s for s in samples if s.board.success and s.still]
    if len(good) < max(3, config.min_poses):
        raise HandEyeError(f"eye-to-hand calibration needs >= {max(3, config.min_poses)} poses "
                           f"with the board detected and the arm still, got {len(good)} of "
                           f"{len(samples)}")
    rotations = [s.X_AG.rotation() for s in good]
    spread = max(rotations[0].InvertAndCompose(r).ToAngleAxis().angle() for r in rotations)
    if spread < config.min_rotation_spread:
        raise HandEyeError(f"robot poses rotate by at most {np.degrees(spread):.1f} deg; need "
                           f">= {np.degrees(config.min_rotation_spread):.1f} deg of rotation "
                           "about two or more axes")
    return good


def _linear(samples, method) -> tuple[RigidTransform, RigidTransform]:
    X_BC = [s.board.X_CB.inverse() for s in samples]
    X_GA = [s.X_AG.inverse() for s in samples]
    def rotations(poses):
        return [X.rotation().matrix() for X in poses]

    def translations(poses):
        return [X.translation().reshape(3, 1) for X in poses]

    try:
        R_CA, t_CA, R_BG, t_BG = cv2.calibrateRobotWorldHandEye(
            rotations(X_BC), translations(X_BC), rotations(X_GA), translations(X_GA),
            method=method)
    except cv2.error as error:  # degenerate samples (e.g. a board that does not move)
        raise HandEyeError(
            "the samples do not determine the camera (OpenCV: "
            f"{str(error).strip().splitlines()[-1]}): does the board move with the hand in "
            "the images?") from error
    X_CA = rigid_from_rvec(cv2.Rodrigues(R_CA)[0], t_CA)
    X_BG = rigid_from_rvec(cv2.Rodrigues(R_BG)[0], t_BG)
    return X_CA, X_BG.inverse()


def _project(X_CB: RigidTransform, board: BoardPoseResult, intrinsics) -> np.ndarray:
    rvec, tvec = rvec_from_rigid(X_CB)
    uv, _ = cv2.projectPoints(board.object_points, rvec, tvec, intrinsics.K, intrinsics.dist)
    return uv.reshape(-1, 2) - board.image_points


def _unpack(x) -> tuple[RigidTransform, RigidTransform]:
    return rigid_from_rvec(x[0:3], x[3:6]), rigid_from_rvec(x[6:9], x[9:12])


def _refine(samples, intrinsics, X_CA, X_GB):
    def residuals(x):
        X_CA_, X_GB_ = _unpack(x)
        return np.concatenate([_project(X_CA_ @ s.X_AG @ X_GB_, s.board, intrinsics).ravel()
                               for s in samples])
    x0 = np.concatenate([*rvec_from_rigid(X_CA), *rvec_from_rigid(X_GB)])
    solution = least_squares(residuals, x0, method="lm", x_scale="jac")
    return _unpack(solution.x)


def solve_eye_to_hand(samples: list[HandEyeSample], intrinsics: CameraIntrinsics,
                      config: HandEyeConfig = HandEyeConfig()) -> HandEyeResult:
    """Calibrate ``X_AC`` (and ``X_GB``) from robot poses with the board held by the gripper.

    Samples whose board was not detected are skipped. Raises :class:`HandEyeError` when fewer
    than ``config.min_poses`` usable poses remain or the poses barely rotate.
    """
    good = _check_samples(samples, config)
    X_CA_linear, X_GB = _linear(good, config.method)
    X_CA = X_CA_linear
    if config.refine:
        X_CA, X_GB = _refine(good, intrinsics, X_CA_linear, X_GB)
    residuals, errors = [], []
    for s in good:
        X_CB = X_CA @ s.X_AG @ X_GB
        e = _project(X_CB, s.board, intrinsics)
        errors.append(e)
        distance, angle = pose_error(X_CB, s.board.X_CB)
        residuals.append(PoseResidual(distance, angle, float(np.sqrt(np.mean(np.sum(e**2, 1))))))
    rms = float(np.sqrt(np.mean(np.sum(np.concatenate(errors) ** 2, 1))))
    status = "ok" if rms <= config.max_rms_px else "reprojection_error_too_large"
    _log.info("eye-to-hand: %d poses, RMS %.3f px (%s)", len(good), rms, status)
    return HandEyeResult(status == "ok", status, X_CA.inverse(), X_GB, rms, residuals, len(good),
                         X_CA_linear.inverse())
