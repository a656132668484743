"""Bad input to the apps, table-driven: each is stopped before any model runs or any twin
starts, with exit code 2, a message that says what to change, no trial logged and no motion.

The apps run in-process (their ``main(argv)``); ``StationSimulation`` is made to fail the test
if anything builds a twin, so "nothing moved" is checked, not assumed."""

from __future__ import annotations

import importlib.util
import sqlite3

import pytest
import trimesh

from cell.paths import REPO_ROOT


def _app(name: str):
    spec = importlib.util.spec_from_file_location(f"bad_input_{name}",
                                                  REPO_ROOT / "apps" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("inputs")
    trimesh.creation.capsule(height=100.0, radius=20.0).export(root / "capsule_mm.stl")
    box = trimesh.creation.box((0.06, 0.06, 0.12))
    box.export(root / "box.obj")
    open_box = box.copy()
    open_box.faces = open_box.faces[:-2]
    open_box.export(root / "open_box.obj")
    (root / "corrupt.pt").write_bytes(b"not a checkpoint at all")
    import numpy as np

    from planner.grasp_io import Grasp, GraspSet, save_grasps
    X = np.eye(4)
    X[2, 3] = 0.12
    save_grasps(root / "for_box_6x6x12.json",
                GraspSet([Grasp(X, np.zeros(7))], {"name": "box_6x6x12"}, "sa", {}))
    with sqlite3.connect(root / "empty.sqlite"):
        pass
    from trial.log import TrialLog
    with TrialLog(root / "empty_log.sqlite"):
        pass
    (root / "objects_missing").mkdir()
    return root


CASES = [
    # run_grasp_trial: the main job
    ("run_grasp_trial", ["--sa-iterations", "0"], "--sa-iterations must be >= 1"),
    ("run_grasp_trial", ["--trials", "0"], "--trials must be >= 1"),
    ("run_grasp_trial", ["--scenario", "nope"], "unknown scenario 'nope'; valid: default"),
    ("run_grasp_trial", ["--scenario", "default", "{tmp}/missing.yaml"], "does not exist"),
    ("run_grasp_trial", ["--object", "{tmp}/capsule_mm.stl"], "--scale 0.001"),
    ("run_grasp_trial", ["--object", "{tmp}/open_box.obj"], "--repair"),
    ("run_grasp_trial", ["--grasp-source", "graspit"], "unknown grasp source 'graspit'"),
    ("run_grasp_trial", ["--grasp-source", "multifingan", "--checkpoint", "{tmp}/none.pt"],
     "train_multifingan"),
    ("run_grasp_trial", ["--grasp-source", "multifingan", "--checkpoint", "{tmp}/corrupt.pt"],
     "not a readable Multi-FinGAN checkpoint"),
    ("run_grasp_trial", ["--object", "no_such_object"], "unknown object 'no_such_object'"),
    ("run_grasp_trial", ["--log", "/proc/nope/x.sqlite"], "cannot create anything in /proc"),
    ("run_grasp_trial", ["--scale", "0.001"], "--scale is for a mesh file"),
    ("run_grasp_trial", ["--judge", "operator"], "--judge is for --hardware"),
    ("run_grasp_trial", ["--hardware", "--meshcat"], "--meshcat is for the twin"),
    ("run_grasp_trial", ["--repair"], "--repair is for a mesh file"),
    ("run_grasp_trial", ["--completion-checkpoint", "{tmp}/corrupt.pt"],
     r"^error: --completion network: \S+corrupt.pt is not a readable completion checkpoint"),
    ("run_grasp_trial", ["--scenario", "no_camera"], "'camera0' is not a camera"),
    ("run_grasp_trial", ["--grasps", "5"], "--grasps is for the multifingan source, not .sa."),
    ("run_grasp_trial", ["--approach-cone", "60"],
     "--approach-cone is for the multifingan source, not .sa."),
    ("run_grasp_trial", ["--grasp-source", "multifingan", "--approach-cone", "200"],
     r"^error: --approach-cone: approach_cone_deg must be in \(0, 180\]"),
    ("run_grasp_trial", ["--grasp-source", "multifingan", "--sa-iterations", "5"],
     "--sa-iterations is for the sa source, not .multifingan."),
    ("run_grasp_trial", ["--checkpoint", "{tmp}/corrupt.pt"],
     "--checkpoint is for the multifingan source, not .sa."),
    ("run_grasp_trial", ["--grasp-source", "multifingan", "--oracle-perception"],
     "no camera view, which the multifingan source needs; use --grasp-source sa$"),
    ("run_grasp_trial", ["--objects-root", "{tmp}/nowhere"], "not a directory"),
    ("run_grasp_trial", ["--object", "random", "--set", "ycb", "--objects-root",
                         "{tmp}/objects_missing"], "make objects"),
    ("run_grasp_trial", ["--completion", "magic"], "unknown completion 'magic'"),
    ("run_grasp_trial", ["--set", "kitchen"], "invalid choice"),
    # the planner's apps
    ("plan_grasps_sa", ["--object", "{tmp}/capsule_mm.stl", "--out", "{tmp}/g.json"],
     "--scale 0.001"),
    ("plan_grasps_sa", ["--object", "{tmp}/box.obj", "--iterations", "0", "--out",
                        "{tmp}/g.json"], "--iterations must be >= 1"),
    ("plan_grasps_sa", ["--object", "{tmp}/box.obj", "--mu", "-1", "--out", "{tmp}/g.json"],
     "--mu must be > 0"),
    ("plan_grasps_sa", ["--object", "{tmp}/box.obj", "--out", "{tmp}"], "is a directory"),
    ("evaluate_grasps", ["--object", "{tmp}/box.obj", "--grasps", "{tmp}/for_box_6x6x12.json",
                         "--out", "{tmp}/e.json"], "made for object 'box_6x6x12', not 'box'"),
    ("evaluate_grasps", ["--object", "{tmp}/box.obj", "--grasps", "{tmp}/none.json",
                         "--out", "{tmp}/e.json"], "does not exist"),
    # grasp sampling on rendered views
    ("sample_grasps", ["--source", "sa", "--views", "0", "--object", "box_6x6x12", "--out",
                       "{tmp}/s.json"], "--views must be >= 1"),
    ("sample_grasps", ["--source", "sa", "--object", "no_such_box", "--out", "{tmp}/s.json"],
     "unknown object 'no_such_box'"),
    ("sample_grasps", ["--source", "multifingan", "--checkpoint", "{tmp}/corrupt.pt",
                       "--object", "box_6x6x12", "--out", "{tmp}/s.json"],
     "not a readable Multi-FinGAN checkpoint"),
    # calibration, demo, report
    ("calibrate_camera", ["--scenario", "nope", "--out", "{tmp}/cal"], "unknown scenario"),
    ("calibrate_camera", ["--camera", "camera1", "--out", "{tmp}/cal"],
     r"'camera1' is not a camera of the scenario \(it has: camera0\)"),
    ("calibrate_camera", ["--poses", "2", "--out", "{tmp}/cal"], "needs >= 4 robot poses"),
    ("station_demo", ["--scenario", "nope"], "unknown scenario"),
    ("station_demo", ["--object", "teapot"], "unknown object 'teapot'"),
    ("trial_report", ["--log", "{tmp}/empty_log.sqlite", "--trial", "99"],
     "No trial with id 99 .* holds no trials"),
    ("trial_report", ["--log", "{tmp}/no_log.sqlite"], "no trial log"),
    # the hardware tools and their stand-ins
    ("move_arm", ["--to", "0.1", "0.2"], "7 joint positions"),
    ("move_arm", ["--to", "ready", "--scenario", "nope"], "unknown scenario"),
    ("move_arm", ["--hardware", "--to", "ready"], "in-process only"),
    ("panda_lcm_sim", ["--lag", "0"], "--lag must be > 0"),
    ("barrett_can_sim", ["--speed", "-1"], "--speed must be > 0"),
    ("barrett_serial_sim", ["--object-at", "-1"], "--object-at must be >= 0"),
    # the benchmark experiment
    ("benchmark", ["--sources", "graspit", "--out", "{tmp}/b"], "--sources graspit: valid are"),
    ("benchmark", ["--sets", "ycb,shapenet", "--out", "{tmp}/b"], "valid are ycb, egad"),
    ("benchmark", ["--poses", "0", "--out", "{tmp}/b"], "--poses must be >= 1"),
    ("benchmark", ["--ablation", "nolosses", "--out", "{tmp}/b"], "give NAME=CHECKPOINT"),
    ("benchmark", ["--ablation", "a={tmp}/missing.pt", "--out", "{tmp}/b"], "--checkpoint"),
    ("benchmark", ["--variant", "untrained", "--out", "{tmp}/b"], "give NAME=CHECKPOINT"),
    ("benchmark", ["--variant", "a b={repo}/models/checkpoints/multifingan.pt", "--out",
                   "{tmp}/b"], "NAME of letters"),
    ("benchmark", ["--variant", "u={repo}/models/checkpoints/multifingan.pt", "--ablation",
                   "u={repo}/models/checkpoints/multifingan.pt", "--out", "{tmp}/b"],
     "must be given once"),
    ("benchmark", ["--objects-root", "{tmp}/none", "--out", "{tmp}/b"], "make_objects"),
    ("benchmark", ["--report-only", "--out", "{tmp}/b"], "no log"),
    # the physics audit of the grasp data
    ("audit_grasp_data", ["--data", "{tmp}/nowhere", "--out", "{tmp}/audit"],
     r"^error: --data \S+nowhere is not a directory"),
    ("audit_grasp_data", ["--split", "test", "--data", "{tmp}", "--out", "{tmp}/audit"],
     "--split 'test' is not a split of the grasp data; valid: train, val"),
    ("audit_grasp_data", ["--split", "val", "--data", "{tmp}", "--out", "{tmp}/audit"],
     r"--split val: \S+ holds no complete object of it \(made: none\)"),
    ("audit_grasp_data", ["--grasps", "0", "--data", "{tmp}", "--out", "{tmp}/audit"],
     "--grasps must be >= 1, got 0"),
]


@pytest.fixture
def no_twin(monkeypatch):
    """Building a twin (or streaming to one), or an object's SDF grid, fails the test."""
    from planner.sdf_grid import ObjectSdf
    from station.twin.runner import StationSimulation

    def refuse(self, *args, **kwargs):
        raise AssertionError("a twin was started for bad input")

    def no_grid(*args, **kwargs):
        raise AssertionError("an SDF grid was built for bad input")

    monkeypatch.setattr(StationSimulation, "__init__", refuse)
    monkeypatch.setattr(ObjectSdf, "from_mesh", no_grid)


def test_at_least_twenty_bad_inputs_across_the_apps():
    assert len(CASES) >= 20 and len({app for app, _, _ in CASES}) >= 6


@pytest.mark.parametrize(("app", "args", "message"), CASES,
                         ids=[f"{a}:{' '.join(x)[:40]}" for a, x, _ in CASES])
def test_bad_input_stops_before_any_work(app, args, message, files, tmp_path, capsys,
                                         no_twin):
    import re

    log = tmp_path / "trials.sqlite"
    argv = [a.replace("{tmp}", str(files)).replace("{repo}", str(REPO_ROOT)) for a in args]
    if app in ("run_grasp_trial", "audit_grasp_data"):
        argv = ["--log", str(log), *argv]
    parsed = True
    try:
        code = _app(app).main(argv)
    except SystemExit as exit_:  # argparse's own errors
        code, parsed = exit_.code, False
    err = capsys.readouterr().err
    assert code == 2, err
    assert re.search(message, err, re.MULTILINE), err
    if parsed:  # argparse prints its usage line above its own error line
        assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    assert not log.exists(), "a trial log was written for bad input"
    assert not (files / "g.json").exists() and not (files / "e.json").exists()
    assert not (files / "audit").exists()
