"""Board detection and pose on synthetic warps of the board texture with known poses, the
typed failure when the board is not visible, intrinsics from the camera config, and the
scenario fragment."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from calibration import (
    DEFAULT_BOARD,
    BoardNotVisibleError,
    CameraIntrinsics,
    CameraIntrinsicsError,
    camera_pose_from_board,
    camera_scenario_fragment,
    detect_board_pose,
    pose_error,
    synthetic_board_view,
)
from station.scenario import d435_camera_config, load_scenario

INTRINSICS = CameraIntrinsics.from_camera_config(d435_camera_config())


def _random_X_CB(rng) -> RigidTransform:
    R = RollPitchYaw(rng.uniform(-1, 1, 3) * np.radians([30, 30, 40])).ToRotationMatrix()
    centre = np.array([*rng.uniform(-0.05, 0.05, 2), rng.uniform(0.45, 0.75)])
    half = np.array([DEFAULT_BOARD.size[0] / 2, DEFAULT_BOARD.size[1] / 2, 0.0])
    return RigidTransform(R, centre - R.multiply(half))


def test_intrinsics_come_from_the_camera_config():
    config = d435_camera_config()
    assert (INTRINSICS.width, INTRINSICS.height) == (config.width, config.height)
    assert INTRINSICS.fx == config.focal.x and INTRINSICS.fy == config.focal.y
    assert (INTRINSICS.cx, INTRINSICS.cy) == (config.width / 2 - 0.5, config.height / 2 - 0.5)
    with pytest.raises(CameraIntrinsicsError, match="640x480"):
        detect_board_pose(np.zeros((100, 100), np.uint8), INTRINSICS)


def test_synthetic_warps_give_the_known_pose():
    rng = np.random.default_rng(1)
    errors = []
    for _ in range(8):
        X_CB = _random_X_CB(rng)
        result = detect_board_pose(synthetic_board_view(X_CB, INTRINSICS, rng=rng), INTRINSICS)
        assert result.success, result.status
        assert result.n_corners == 24 and result.reprojection_error_px < 0.3
        errors.append(pose_error(result.X_CB, X_CB))
    distance, angle = np.mean(errors, axis=0)
    assert distance <= 1e-3 and np.degrees(angle) <= 0.2, (distance, np.degrees(angle))


def test_board_not_visible_is_a_typed_failure():
    blank = np.full((INTRINSICS.height, INTRINSICS.width, 3), 120, np.uint8)
    result = detect_board_pose(blank, INTRINSICS)
    assert not result.success and result.status == "board_not_visible" and result.X_CB is None
    with pytest.raises(BoardNotVisibleError, match="board_not_visible"):
        result.require()
    with pytest.raises(BoardNotVisibleError, match="in the camera's view"):
        camera_pose_from_board(blank, INTRINSICS, RigidTransform())
    failed = camera_pose_from_board(blank, INTRINSICS, RigidTransform(), require=False)
    assert not failed.success and failed.X_WC is None


def test_extrinsics_from_board_at_known_pose():
    X_WB = RigidTransform(RollPitchYaw(np.radians([180.0, 0.0, 0.0])), [0.2, 0.0, 0.005])
    X_CB = _random_X_CB(np.random.default_rng(5))
    X_WC = X_WB @ X_CB.inverse()
    result = camera_pose_from_board(synthetic_board_view(X_CB, INTRINSICS), INTRINSICS, X_WB)
    distance, angle = pose_error(result.X_WC, X_WC)
    assert result.success and distance < 2e-3 and np.degrees(angle) < 0.2


def test_scenario_fragment_loads_back_with_the_calibrated_pose():
    X_WC = RigidTransform(RollPitchYaw(-2.3, 0.05, 0.1), [0.55, -0.6, 0.6])
    fragment = camera_scenario_fragment(d435_camera_config(), X_WC)
    camera = load_scenario(data=fragment).cameras["camera0"]
    assert camera.X_PB.base_frame == "world" and camera.focal.x == 615.0
    np.testing.assert_allclose(camera.X_PB.GetDeterministicValue().GetAsMatrix4(),
                               X_WC.GetAsMatrix4(), atol=1e-9)
