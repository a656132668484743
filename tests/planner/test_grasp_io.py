"""The grasp JSON format: round trip and errors that name the field."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planner.grasp_io import Grasp, GraspFileError, GraspSet, load_grasps, save_grasps


def _grasp(z=0.1, cls=2):
    X = np.eye(4)
    X[2, 3] = z
    return Grasp(X, np.linspace(0, 0.6, 7), cls, {"epsilon": 0.2}, extra={"note": "kept"})


def test_round_trip(tmp_path):
    gs = GraspSet([_grasp(), _grasp(0.2, None)], {"name": "box"}, "sa", {"seed": 3})
    path = save_grasps(tmp_path / "g.json", gs)
    back = load_grasps(path)
    X, q = back.arrays()
    np.testing.assert_allclose(X[:, 2, 3], [0.1, 0.2])
    np.testing.assert_allclose(q[0], np.linspace(0, 0.6, 7))
    assert back.grasps[1].grasp_class is None and back.grasps[0].scores == {"epsilon": 0.2}
    assert back.grasps[0].extra == {"note": "kept"} and back.metadata == {"seed": 3}


@pytest.mark.parametrize("mutate, message", [
    (lambda g: g.pop("q"), r"grasps\[0\]: missing field 'q'"),
    (lambda g: g.update(q=[0] * 6), r"grasps\[0\]\.q must have shape \(7,\)"),
    (lambda g: g.update(q=[0, 0, 0, 0, 0, 0, "x"]), r"grasps\[0\]\.q must be numbers"),
    (lambda g: g["X_OH"][0].__setitem__(3, float("nan")), r"X_OH contains NaN"),
    (lambda g: g["X_OH"][0].__setitem__(0, 2.0), "not a proper rotation"),
    (lambda g: g.update({"class": 9}), r"class must be null or an integer 0\.\.6"),
])
def test_malformed_grasps_name_the_field(tmp_path, mutate, message):
    data = GraspSet([_grasp()]).to_json()
    mutate(data["grasps"][0])
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(GraspFileError, match=message):
        load_grasps(path)


def test_unreadable_files(tmp_path):
    with pytest.raises(GraspFileError, match="does not exist"):
        load_grasps(tmp_path / "missing.json")
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(GraspFileError, match="not readable JSON"):
        load_grasps(tmp_path / "x.json")
    (tmp_path / "y.json").write_text('{"grasps": 3}')
    with pytest.raises(GraspFileError, match="'grasps' must be a list"):
        load_grasps(tmp_path / "y.json")
