"""apps/sample_grasps.py: both sources (the trial's registry) on a primitive seen by the twin,
grasps written in the object's true frame with timings; bad input stops before any work."""

from __future__ import annotations

import json

import numpy as np

import apps.sample_grasps as app
from models.multifingan import MultiFinGan
from planner.grasp_io import load_grasps


def test_both_sources_write_grasps_in_the_true_frame(tmp_path):
    checkpoint = MultiFinGan().save(tmp_path / "untrained.pt", {"epochs_run": 0})
    out = tmp_path / "mf.json"
    assert app.main(["--source", "multifingan", "--checkpoint", str(checkpoint), "--object",
                     "box_6x6x12", "--views", "1", "--grasps", "12", "--out", str(out)]) == 0
    grasps = load_grasps(out)
    X, q = grasps.arrays()
    assert grasps.source == "multifingan" and X.shape == (12, 4, 4) and q.shape == (12, 7)
    meta = grasps.metadata
    assert meta["views_ok"] == 1 and meta["source"] == "multifingan"
    assert {"views", "sdf", "generate", "sample_and_refine", "sample_refine"} <= set(
        meta["timings_s"])
    assert meta["source_metadata"][0]["checkpoint_epochs"] == 0
    # In the box's own frame (centred at its centroid), the palms face the box from outside.
    reach = np.linalg.norm(X[:, :3, 3], axis=1)
    assert np.all(reach > 0.03) and np.all(reach < 0.3)
    out_sa = tmp_path / "sa.json"
    assert app.main(["--source", "sa", "--sa-iterations", "300", "--object", "box_6x6x12",
                     "--views", "1", "--out", str(out_sa)]) == 0
    data = json.loads(out_sa.read_text())
    assert data["source"] == "sa" and data["metadata"]["source_metadata"][0]["iterations"] == 300


def test_bad_input_exits_2(tmp_path, capsys):
    assert app.main(["--source", "multifingan", "--checkpoint", str(tmp_path / "none.pt"),
                     "--object", "box_6x6x12", "--out", str(tmp_path / "g.json")]) == 2
    assert "train_multifingan" in capsys.readouterr().err
    assert app.main(["--source", "sa", "--views", "0", "--object", "box_6x6x12",
                     "--out", str(tmp_path / "g.json")]) == 2
    assert app.main(["--source", "sa", "--object", "no_such_box",
                     "--out", str(tmp_path / "g.json")]) == 2
    assert not (tmp_path / "g.json").exists()


def test_a_mesh_file_of_ones_own_is_sampled_as_the_trial_takes_it(tmp_path, monkeypatch,
                                                                  capsys):
    """``--object FILE --scale``: the mesh read and checked as ``run_grasp_trial`` does, built
    once as an object of set ``user`` (under ``data/user_objects`` of the working directory)
    and sampled on views of the twin like a named object."""
    import trimesh

    monkeypatch.chdir(tmp_path)
    trimesh.creation.box((60.0, 60.0, 120.0)).export(tmp_path / "box_mm.stl")
    out = tmp_path / "own.json"
    assert app.main(["--source", "sa", "--sa-iterations", "300", "--object",
                     str(tmp_path / "box_mm.stl"), "--scale", "0.001", "--views", "1",
                     "--out", str(out)]) == 0
    grasps = load_grasps(out)
    assert grasps.object["set"] == "user" and len(grasps.grasps) > 0
    np.testing.assert_allclose(grasps.metadata["object_extents_m"], [0.06, 0.06, 0.12],
                               atol=1e-4)
    assert grasps.metadata["views_ok"] == 1
    assert (tmp_path / "data" / "user_objects").is_dir()
    capsys.readouterr()
    # In millimetres without --scale: refused before any work, as by run_grasp_trial.
    assert app.main(["--source", "sa", "--object", str(tmp_path / "box_mm.stl"),
                     "--out", str(tmp_path / "g.json")]) == 2
    assert "--scale 0.001" in capsys.readouterr().err
    assert app.main(["--source", "sa", "--object", "box_6x6x12", "--scale", "0.001",
                     "--out", str(tmp_path / "g.json")]) == 2
    assert "--scale is for a mesh file" in capsys.readouterr().err
    assert not (tmp_path / "g.json").exists()
