"""Interpenetration volume against exact boolean intersections (manifold3d)."""

from __future__ import annotations

import manifold3d
import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from planner.interpenetration import (
    InterpenetrationConfig,
    Primitives,
    interpenetration_volumes,
    primitive_signed_distance,
)
from planner.sdf_grid import ObjectSdf


def _manifold(mesh: trimesh.Trimesh) -> manifold3d.Manifold:
    return manifold3d.Manifold(manifold3d.Mesh(
        vert_properties=np.asarray(mesh.vertices, np.float32),
        tri_verts=np.asarray(mesh.faces, np.uint32)))


def exact_intersection(a: trimesh.Trimesh, b: trimesh.Trimesh) -> float:
    return (_manifold(a) ^ _manifold(b)).volume()


def _pose(rotvec, translation) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    X[:3, 3] = translation
    return X


def _primitive_mesh(kind: int, size: np.ndarray, X: np.ndarray) -> trimesh.Trimesh:
    mesh = (trimesh.creation.box(2 * size) if kind == 0
            else trimesh.creation.cylinder(size[0], 2 * size[2], sections=256))
    mesh.apply_transform(X)
    return mesh


CASES = [  # (object, primitive kind, size, pose)
    ("sphere", 0, [0.02, 0.01, 0.03], _pose([0, 0, 0], [0.04, 0, 0])),
    ("sphere", 1, [0.015, 0.015, 0.02], _pose([0.3, 0.3, 0], [0, 0.035, 0.01])),
    ("box", 0, [0.01, 0.01, 0.05], _pose([0, 0.5, 0.2], [0.03, 0.01, 0.0])),
    ("box", 1, [0.01, 0.01, 0.03], _pose([0.7, 0, 0], [0.0, 0.045, 0.05])),
]


@pytest.fixture(scope="module")
def objects():
    meshes = {"sphere": trimesh.creation.icosphere(4, 0.04),
              "box": trimesh.creation.box((0.06, 0.08, 0.12))}
    return {k: (m, ObjectSdf.from_mesh(m)) for k, m in meshes.items()}


@pytest.mark.parametrize("case", CASES, ids=[f"{c[0]}-{'box' if c[1] == 0 else 'cyl'}"
                                             for c in CASES])
def test_volume_matches_exact_boolean(objects, case):
    name, kind, size, X = case
    mesh, sdf = objects[name]
    size = np.array(size)
    expected = exact_intersection(mesh, _primitive_mesh(kind, size, X))
    assert expected > 1e-6  # the case really intersects (> 1 cm^3)
    prims = Primitives(np.array([kind]), size[None], X[None], np.array([0]))
    volume = interpenetration_volumes(sdf, prims, 1)[0]
    assert volume == pytest.approx(expected, rel=0.05)


def test_volume_converges_with_resolution(objects):
    mesh, sdf = objects["sphere"]
    name, kind, size, X = CASES[0]
    expected = exact_intersection(mesh, _primitive_mesh(kind, np.array(size), X))
    prims = Primitives(np.array([kind]), np.array([size]), X[None], np.array([0]))
    errors = [abs(interpenetration_volumes(sdf, prims, 1, InterpenetrationConfig(
        fine_cell=h))[0] - expected) / expected for h in (0.004, 0.001, 0.00025)]
    assert errors[-1] < 0.01
    assert errors[-1] <= errors[0]


def test_separated_primitives_have_zero_volume_and_owners_sum(objects):
    mesh, sdf = objects["box"]
    far = _pose([0, 0, 0], [0.2, 0, 0])
    touching = CASES[2][3]
    prims = Primitives(np.array([0, 0, 0]), np.array([[0.01, 0.01, 0.05]] * 3),
                       np.stack([far, touching, touching]), np.array([0, 1, 1]))
    volumes = interpenetration_volumes(sdf, prims, 2)
    single = interpenetration_volumes(sdf, Primitives(prims.kind[1:2], prims.size[1:2],
                                                      prims.X[1:2], np.array([0])), 1)[0]
    assert volumes[0] == 0.0
    assert volumes[1] == pytest.approx(2 * single, rel=1e-12)


def test_invariant_under_rigid_motion(objects):
    mesh, sdf = objects["box"]
    _, kind, size, X = CASES[2]
    base = interpenetration_volumes(sdf, Primitives(np.array([kind]), np.array([size]), X[None],
                                                    np.array([0])), 1)[0]
    motion = _pose([0.2, -0.4, 1.0], [0.3, 0.1, -0.2])
    moved_mesh = mesh.copy()
    moved_mesh.apply_transform(motion)
    moved = interpenetration_volumes(ObjectSdf.from_mesh(moved_mesh), Primitives(
        np.array([kind]), np.array([size]), (motion @ X)[None], np.array([0])), 1)[0]
    assert moved == pytest.approx(base, rel=0.01)


def test_primitive_signed_distance_is_analytic():
    p = np.array([[0.03, 0, 0], [0, 0, 0], [0.0, 0.0, 0.05], [0.02, 0.0, 0.0]])
    kind = np.array([0, 0, 1, 1])
    size = np.array([[0.01, 0.02, 0.03], [0.01, 0.02, 0.03], [0.01, 0.01, 0.02],
                     [0.01, 0.01, 0.02]])
    np.testing.assert_allclose(primitive_signed_distance(kind, size, p),
                               [0.02, -0.01, 0.03, 0.01], atol=1e-12)
