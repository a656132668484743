"""apps/evaluate_grasps.py and object loading: results written, bad input rejected clearly."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from cell.paths import REPO_ROOT
from objects import ObjectSetConfig, UnknownObjectError, materialize_objects
from planner.grasp_io import Grasp, GraspSet, load_grasps, save_grasps
from planner.objects import load_object
from planner.sdf_grid import MeshError

APP = str(REPO_ROOT / "apps" / "evaluate_grasps.py")
SIDE = np.column_stack([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])


@pytest.fixture(scope="module")
def primitives_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("objects")
    result = materialize_objects(ObjectSetConfig(root=root, sets=("primitives",), workers=1))
    assert result.success
    return root


def _wrap_grasps(radius: float) -> GraspSet:
    grasps = []
    for z in (-0.02, 0.0, 0.02):
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = SIDE, [radius + 0.0008, 0, z]  # palm 0.8 mm away
        grasps.append(Grasp(X, np.zeros(7)))
    far = np.eye(4)
    far[:3, 3] = [0.5, 0, 0]
    grasps.append(Grasp(far, np.zeros(7)))
    return GraspSet(grasps, {"name": "cylinder_r4_h15"}, "test")


def _run(*args):
    return subprocess.run([sys.executable, APP, *args], capture_output=True, text=True,
                          cwd=REPO_ROOT, timeout=300)


def test_app_writes_scores_and_contacts(tmp_path, primitives_root):
    save_grasps(tmp_path / "in.json", _wrap_grasps(0.04))
    out = tmp_path / "out.json"
    run = _run("--object", "cylinder_r4_h15", "--objects-root", str(primitives_root),
               "--grasps", str(tmp_path / "in.json"), "--out", str(out), "--close-hand")
    assert run.returncode == 0, run.stderr
    result = load_grasps(out)
    scores = [g.scores for g in result.grasps]
    assert all(s["force_closure"] and s["epsilon"] > 0 for s in scores[:3])
    assert not scores[3]["force_closure"] and scores[3]["n_contacts"] == 0
    assert {c["link"] for c in result.grasps[0].contacts} >= {"bh_finger_13_link"}
    assert result.grasps[0].extra["finger_stop"][0].endswith("contact")


@pytest.mark.parametrize("args, message", [
    (["--object", "no_such_object"], "unknown object 'no_such_object'.*known, e.g."),
    (["--object", "/nonexistent/mesh.obj"], "does not exist"),
])
def test_app_rejects_bad_objects(tmp_path, primitives_root, args, message):
    save_grasps(tmp_path / "in.json", _wrap_grasps(0.04))
    run = _run(*args, "--objects-root", str(primitives_root), "--grasps",
               str(tmp_path / "in.json"), "--out", str(tmp_path / "o.json"))
    assert run.returncode == 2
    assert re.search(message, run.stderr), run.stderr


def test_app_rejects_malformed_and_nan_grasps(tmp_path, primitives_root):
    data = _wrap_grasps(0.04).to_json()
    data["grasps"][1]["X_OH"][0][3] = float("nan")
    (tmp_path / "nan.json").write_text(json.dumps(data))
    run = _run("--object", "cylinder_r4_h15", "--objects-root", str(primitives_root),
               "--grasps", str(tmp_path / "nan.json"), "--out", str(tmp_path / "o.json"))
    assert run.returncode == 2 and "grasps[1].X_OH contains NaN" in run.stderr


def test_load_object_by_path_and_watertightness(tmp_path, primitives_root):
    mesh = trimesh.creation.box((0.05, 0.05, 0.05))
    mesh.export(tmp_path / "box.stl")
    loaded = load_object(str(tmp_path / "box.stl"))
    assert loaded.name == "box" and loaded.info.max_radius == pytest.approx(0.0433, abs=1e-3)
    mesh.update_faces(np.arange(len(mesh.faces)) != 0)
    mesh.export(tmp_path / "open.stl")
    with pytest.raises(MeshError, match="not watertight.*--repair"):
        load_object(str(tmp_path / "open.stl"))
    assert load_object(str(tmp_path / "open.stl"), repair=True).mesh.is_watertight
    with pytest.raises(UnknownObjectError, match="known"):
        load_object("nope", primitives_root)
