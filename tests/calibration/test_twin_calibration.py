"""Calibration on the simulated twin's renders (station ports only): board pose at ~0.6 m, the
camera pose from the board at a known pose, eye-to-hand with the board held by the hand, and the
app's hardware exit."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform, RollPitchYaw

from calibration import (
    DEFAULT_BOARD,
    EyeToHandConfig,
    configured_camera_pose,
    held_board_scenario,
    pose_error,
    run_board_extrinsics,
    run_eye_to_hand,
)
from station.scenario import load_scenario
from station.twin.runner import StationSimulation


@pytest.fixture(scope="module")
def base_scenario():
    scenario = load_scenario()
    scenario.object = None
    scenario.plant_config.contact_model = "point"
    return scenario


@pytest.fixture(scope="module")
def true_X_WC(base_scenario):
    sim = StationSimulation(base_scenario)
    return configured_camera_pose(sim.plant, base_scenario.cameras["camera0"])


def _board_facing_camera(tilt_rpy_deg, distance: float = 0.6) -> RigidTransform:
    R = RollPitchYaw(np.radians(tilt_rpy_deg)).ToRotationMatrix()
    half = np.array([DEFAULT_BOARD.size[0] / 2, DEFAULT_BOARD.size[1] / 2, 0.0])
    return RigidTransform(R, np.array([0.0, 0.0, distance]) - R.multiply(half))


def test_twin_renders_give_board_and_camera_pose(base_scenario, true_X_WC):
    board_errors, camera_errors = [], []
    for tilt in ([0, 0, 10], [30, 0, -20], [0, 35, 15], [-20, -20, 30]):
        X_CB = _board_facing_camera(tilt)
        scenario = copy.deepcopy(base_scenario)
        scenario.board.X_WB = Transform(true_X_WC @ X_CB)
        result = run_board_extrinsics(StationSimulation(scenario), scenario)
        assert result.success and result.board.n_corners == 24, result.status
        board_errors.append(pose_error(result.board.X_CB, X_CB))
        camera_errors.append(pose_error(result.X_WC, true_X_WC))
    for errors in (board_errors, camera_errors):
        distance, angle = np.mean(errors, axis=0)
        assert distance <= 3e-3 and np.degrees(angle) <= 0.5, (distance, np.degrees(angle))


def test_eye_to_hand_on_the_twin_recovers_the_camera(base_scenario, true_X_WC):
    scenario = held_board_scenario(base_scenario)
    sim = StationSimulation(scenario)
    # Teleporting between poses is a simulation shortcut (the app moves through panda.position
    # with arm_move_to); the samples are still read from the station's ports.
    run = run_eye_to_hand(sim, sim.plant, scenario, sim.set_arm_positions,
                          EyeToHandConfig(n_poses=10, seed=0))
    assert run.result.success and run.result.n_poses >= 8, run.result.status
    distance, angle = pose_error(run.X_WC, true_X_WC)
    assert distance <= 3e-3 and np.degrees(angle) <= 0.5, (distance, np.degrees(angle))
    context = sim.plant.CreateDefaultContext()
    X_GB = sim.plant.CalcRelativeTransform(context, sim.plant.GetFrameByName("panda_link8"),
                                           sim.plant.GetFrameByName("charuco_board"))
    distance, angle = pose_error(run.result.X_GB, X_GB)
    assert distance <= 3e-3 and np.degrees(angle) <= 0.5
    assert max(r.translation for r in run.result.residuals) < 3e-3


def test_board_missing_from_the_twin_is_a_typed_error(base_scenario):
    from calibration import BoardNotVisibleError

    scenario = copy.deepcopy(base_scenario)
    scenario.board.add = False
    with pytest.raises(BoardNotVisibleError, match="board_not_visible"):
        run_board_extrinsics(StationSimulation(scenario), scenario)


def test_app_on_hardware_finds_the_camera_from_a_recording(tmp_path, capsys):
    """--hardware --method board on a RealSense recording of the twin's view (what a D435
    would see): the X_WC the board method finds on the twin itself; eye-to-hand on the cell
    needs an LCM bus (the default scenario's is in-process)."""
    import importlib.util
    import json

    from cell.paths import REPO_ROOT

    def load(name):
        spec = importlib.util.spec_from_file_location(name, REPO_ROOT / "apps" / f"{name}.py")
        app = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(app)
        return app

    recording = tmp_path / "view.db3"
    assert load("record_twin_view").main(["--out", str(recording), "--frames", "2"]) == 0
    app = load("calibrate_camera")
    assert app.main(["--hardware", "--method", "board", "--recording", str(recording),
                     "--out", str(tmp_path / "cal")]) == 0
    report = json.loads((tmp_path / "cal" / "report.json").read_text())
    # The same answer as the board method on the twin itself (the recording path is faithful);
    # that method's own error at this oblique board view is ~9 mm / 0.7 deg.
    from station.scenario import load_scenario
    scenario = load_scenario("default")
    twin = run_board_extrinsics(StationSimulation(scenario), scenario).X_WC
    np.testing.assert_allclose(report["X_WC"]["translation"], twin.translation(), atol=5e-4)
    assert report["error_to_reference_mm"] < 15.0
    assert (tmp_path / "cal" / "camera_pose.scenario.yaml").is_file()
    assert app.main(["--hardware", "--out", str(tmp_path / "cal2")]) == 2  # default: memq
    assert "in-process only" in capsys.readouterr().err


def test_planned_mover_reaches_views_within_franka_limits(base_scenario):
    """Calibration moves the arm the way the trial does: planned with the held board as part
    of the robot, timed, checked at 1 kHz, streamed; a target in collision sends nothing."""
    from calibration import PlannedMover, plan_board_views
    from motion import PlanningModel, check_command_stream

    scenario = held_board_scenario(base_scenario)
    sim = StationSimulation(scenario)
    model = PlanningModel.for_scenario(scenario)
    X_WC = configured_camera_pose(sim.plant, scenario.cameras["camera0"])
    targets = plan_board_views(model, X_WC, EyeToHandConfig().mount.X_PB, 2,
                               np.random.default_rng(1))
    assert len(targets) == 2
    mover = PlannedMover(sim, model)
    for q in targets:
        moved = mover(q)
        assert moved.success, moved.status
        assert np.abs(sim.panda_q() - q).max() < 0.02
    t, Q = mover.stream.arrays()
    assert check_command_stream(t, Q).success
    assert np.abs(Q[-1] - targets[-1]).max() < 1e-9

    into_table = targets[-1].copy()
    into_table[1] = 1.7  # shoulder forward: the hand and board go through the table
    refused = mover(into_table)
    assert not refused.success and refused.status.startswith("plan: "), refused.status
    assert np.array_equal(mover.stream.arrays()[1][-1], Q[-1])  # still holding, nothing sent
