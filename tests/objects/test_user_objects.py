"""A user's own mesh becomes an object of set ``user``: scaled, checked watertight (or
repaired on request), centred at its centre of mass with the stated density, collision pieces
made, cached by content."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from objects import CollisionConfig, MeshProcessingError, find_object
from objects.user import USER_SET, UserMeshConfig, is_mesh_path, user_object

FAST = CollisionConfig(method="convex_hull")


def test_a_millimetre_stl_is_scaled_built_and_cached(tmp_path):
    path = tmp_path / "my box.stl"
    trimesh.creation.box((50.0, 70.0, 110.0)).export(path)
    config = UserMeshConfig(scale=0.001, density=1000.0, collision=FAST)
    record = user_object(path, tmp_path / "cache", config)
    assert record.set_name == USER_SET and record.split == "user"
    assert record.name.startswith("my_box_") and record.watertight and record.mass_valid
    np.testing.assert_allclose(record.extents, [0.05, 0.07, 0.11], atol=1e-9)
    assert record.mass == pytest.approx(1000.0 * 0.05 * 0.07 * 0.11, rel=1e-6)
    assert record.sdf_path.is_file() and record.n_collision_pieces >= 1
    found = find_object(record.name, tmp_path / "cache", set_name=USER_SET)
    assert (found.sdf_path, found.mass) == (record.sdf_path, pytest.approx(record.mass))
    stamp = record.sdf_path.stat().st_mtime_ns
    again = user_object(path, tmp_path / "cache", config)  # cached: nothing rebuilt
    assert again.name == record.name and again.sdf_path.stat().st_mtime_ns == stamp
    other = user_object(path, tmp_path / "cache", UserMeshConfig(scale=0.0005, collision=FAST))
    assert other.name != record.name  # other options, other object
    assert other.extents == pytest.approx([0.025, 0.035, 0.055])


def test_a_mesh_with_a_hole_is_refused_unless_repaired(tmp_path):
    mesh = trimesh.creation.cylinder(0.03, 0.12, sections=32)
    mesh.faces = mesh.faces[:-3]
    path = tmp_path / "holey.obj"
    mesh.export(path)
    with pytest.raises(MeshProcessingError, match="not watertight.*--repair"):
        user_object(path, tmp_path / "cache", UserMeshConfig(collision=FAST))
    repaired = user_object(path, tmp_path / "cache", UserMeshConfig(repair=True, collision=FAST))
    assert repaired.watertight and not repaired.watertight_original
    with pytest.raises(MeshProcessingError, match="does not exist"):
        user_object(tmp_path / "none.obj", tmp_path / "cache")


def test_mesh_paths_are_told_from_object_names():
    assert is_mesh_path("scans/mug.PLY") and is_mesh_path("a/b.obj")
    assert not is_mesh_path("065-a_cups") and not is_mesh_path("random")
