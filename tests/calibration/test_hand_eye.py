"""Eye-to-hand solver on exact synthetic data, and its typed input errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from calibration import (
    DEFAULT_BOARD,
    BoardPoseResult,
    CameraIntrinsics,
    HandEyeError,
    HandEyeSample,
    make_board,
    pose_error,
    rvec_from_rigid,
    solve_eye_to_hand,
)
from station.scenario import d435_camera_config

INTRINSICS = CameraIntrinsics.from_camera_config(d435_camera_config())
X_AC = RigidTransform(RollPitchYaw(np.radians([-135.0, 0.0, 0.0])), [0.55, -0.6, 0.6])
X_GB = RigidTransform(RollPitchYaw(np.radians([150.0, 10.0, 5.0])), [-0.1, 0.08, 0.25])


def _sample(X_AG: RigidTransform, noise_px: float, rng) -> HandEyeSample:
    X_CB = X_AC.inverse() @ X_AG @ X_GB
    points = make_board(DEFAULT_BOARD).getChessboardCorners().astype(float)
    rvec, tvec = rvec_from_rigid(X_CB)
    uv, _ = cv2.projectPoints(points, rvec, tvec, INTRINSICS.K, INTRINSICS.dist)
    uv = uv.reshape(-1, 2) + rng.normal(0.0, noise_px, (len(points), 2))
    board = BoardPoseResult(True, "ok", X_CB, 0.0, len(points), 17, np.arange(len(points)),
                            uv, points)
    return HandEyeSample(X_AG, board)


def _poses(n: int, rng, spread_deg: float = 25.0) -> list[RigidTransform]:
    """Gripper poses holding the board about 0.55 m in front of the camera."""
    X_CB0 = RigidTransform([-0.14, -0.1, 0.55])
    X_AG0 = X_AC @ X_CB0 @ X_GB.inverse()
    poses = []
    for _ in range(n):
        R = RollPitchYaw(rng.uniform(-1, 1, 3) * np.radians(spread_deg)).ToRotationMatrix()
        delta = RigidTransform(R, rng.uniform(-0.05, 0.05, 3))
        poses.append(X_AC @ (X_CB0 @ delta) @ X_GB.inverse() if spread_deg else X_AG0)
    return poses


@pytest.mark.parametrize("noise_px, tol_m, tol_deg", [(0.0, 1e-6, 1e-4), (0.2, 1e-3, 0.1)])
def test_recovers_camera_and_board_mount(noise_px, tol_m, tol_deg):
    rng = np.random.default_rng(0)
    samples = [_sample(X, noise_px, rng) for X in _poses(10, rng)]
    result = solve_eye_to_hand(samples, INTRINSICS)
    assert result.success and result.n_poses == 10 and len(result.residuals) == 10
    for estimate, truth in ((result.X_AC, X_AC), (result.X_GB, X_GB)):
        distance, angle = pose_error(estimate, truth)
        assert distance < tol_m and np.degrees(angle) < tol_deg, (distance, np.degrees(angle))


def test_too_few_or_degenerate_poses_are_typed_errors():
    rng = np.random.default_rng(1)
    with pytest.raises(HandEyeError, match="needs >= 4 poses"):
        solve_eye_to_hand([_sample(X, 0.0, rng) for X in _poses(3, rng)], INTRINSICS)
    missing = [HandEyeSample(X, BoardPoseResult(False, "board_not_visible"))
               for X in _poses(6, rng)]
    with pytest.raises(HandEyeError, match="got 0 of 6"):
        solve_eye_to_hand(missing, INTRINSICS)
    with pytest.raises(HandEyeError, match="rotate by at most"):
        solve_eye_to_hand([_sample(X, 0.0, rng) for X in _poses(5, rng, 0.0)], INTRINSICS)
