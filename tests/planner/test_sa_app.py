"""apps/plan_grasps_sa.py: a short run writes valid grasps; bad input exits non-zero clearly."""

from __future__ import annotations

import subprocess
import sys

import trimesh

from cell.paths import REPO_ROOT
from planner.grasp_io import load_grasps

APP = str(REPO_ROOT / "apps" / "plan_grasps_sa.py")


def _run(*args):
    return subprocess.run([sys.executable, APP, *args], capture_output=True, text=True,
                          cwd=REPO_ROOT, timeout=600)


def test_short_run_writes_scored_grasps(tmp_path):
    trimesh.creation.box((0.06, 0.06, 0.12)).export(tmp_path / "box.obj")
    out = tmp_path / "sa.json"
    run = _run("--object", str(tmp_path / "box.obj"), "--iterations", "300", "--seed", "1",
               "--chains", "4", "--out", str(out))
    assert run.returncode in (0, 1), run.stderr  # 1: ran, but found no force closure
    assert "iteration 300/300" in run.stdout and "time" in run.stdout
    grasps = load_grasps(out)
    assert grasps.source == "sa" and 1 <= len(grasps.grasps) <= 20
    assert all("epsilon" in g.scores for g in grasps.grasps)
    assert grasps.metadata["seed"] == 1
    assert grasps.metadata["iterations"] == 300
    assert grasps.metadata["step_counter"] == [30_000, 30_300]


def test_bad_input_exits_non_zero(tmp_path):
    run = _run("--object", "no_such_object", "--objects-root", str(tmp_path), "--out",
               str(tmp_path / "x.json"))
    assert run.returncode == 2 and "error:" in run.stderr
    run = _run("--object", str(tmp_path / "missing.obj"), "--out", str(tmp_path / "x.json"))
    assert run.returncode == 2 and "does not exist" in run.stderr
    run = _run("--object", "x.obj", "--iterations", "0", "--out", str(tmp_path / "x.json"))
    assert run.returncode == 2 and "--iterations must be >= 1" in run.stderr
