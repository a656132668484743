"""Signed distances: exact triangle queries and the trilinear grid against independent answers."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from stop_counter import StopAfter  # tests/stop_counter.py

from planner.errors import PlannerStopped
from planner.sdf_grid import MeshError, ObjectSdf, SdfGridConfig
from planner.triangles import closest_points_on_triangles


def test_closest_point_on_triangle_beats_dense_sampling(rng):
    a, b, c = rng.normal(size=(3, 2000, 3))
    p = 2 * rng.normal(size=(2000, 3))
    q = closest_points_on_triangles(p, a, b, c)
    u, v = rng.uniform(size=(2, 2000, 300))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    samples = a[:, None] + (b - a)[:, None] * u[..., None] + (c - a)[:, None] * v[..., None]
    sampled = np.linalg.norm(samples - p[:, None], axis=2).min(axis=1)
    assert np.all(np.linalg.norm(q - p, axis=1) <= sampled + 1e-12)


@pytest.fixture(scope="module")
def box_sdf():
    return ObjectSdf.from_mesh(trimesh.creation.box((0.06, 0.08, 0.12)), SdfGridConfig(cell=0.004))


@pytest.mark.parametrize("mesh", [trimesh.creation.box((0.06, 0.08, 0.12)),
                                  trimesh.creation.cylinder(0.03, 0.1, sections=48)],
                         ids=["box", "cylinder"])
def test_exact_and_grid_agree_with_trimesh(mesh, rng):
    sdf = ObjectSdf.from_mesh(mesh, SdfGridConfig(cell=0.004))
    points = rng.uniform(mesh.bounds[0] - 0.02, mesh.bounds[1] + 0.02, (1500, 3))
    # Brute force over every triangle checks the candidate search (the per-triangle routine is
    # checked above); trimesh's own answer is an independent check at its precision.
    tri = mesh.triangles
    brute = np.array([np.min(np.linalg.norm(closest_points_on_triangles(
        np.repeat(p[None], len(tri), 0), tri[:, 0], tri[:, 1], tri[:, 2]) - p, axis=1))
        for p in points])
    reference = np.where(mesh.contains(points), -brute, brute)
    exact = sdf.exact(points)
    np.testing.assert_allclose(exact.distance, reference, atol=1e-9)
    trimesh_answer = -trimesh.proximity.signed_distance(mesh, points)  # positive inside there
    np.testing.assert_allclose(exact.distance, trimesh_answer, atol=1e-5)
    error = np.abs(sdf.distance(points) - reference)
    near = np.abs(reference) < 0.004
    # Exact grid values near the surface; trilinear interpolation errs by a fraction of a cell
    # at edges and corners. Far away the values are upper bounds within about a band width.
    assert np.max(error[near]) < 0.5 * sdf.spacing
    assert np.max(error) < sdf.config.band


def test_normals_point_outwards(box_sdf):
    points = np.array([[0.05, 0, 0], [0, -0.06, 0], [0, 0, 0.07], [0.02, 0, 0]])
    query = box_sdf.exact(points)
    np.testing.assert_allclose(query.normal, [[1, 0, 0], [0, -1, 0], [0, 0, 1], [1, 0, 0]],
                               atol=1e-9)
    np.testing.assert_allclose(query.distance, [0.02, 0.02, 0.01, -0.01], atol=1e-9)
    grad = box_sdf.gradient(points[:3])
    np.testing.assert_allclose(grad, query.normal[:3], atol=1e-6)


def test_far_points_are_far(box_sdf):
    assert box_sdf.distance(np.array([[1.0, 0, 0]]))[0] == pytest.approx(0.97, abs=0.01)


def test_open_mesh_is_rejected_with_the_repair():
    mesh = trimesh.creation.box((0.05, 0.05, 0.05))
    mesh.update_faces(np.arange(len(mesh.faces)) != 0)
    with pytest.raises(MeshError, match="not watertight.*repair"):
        ObjectSdf.from_mesh(mesh)


SMALL_CHUNKS = SdfGridConfig(cell=0.004, near_chunk=500, inside_chunk=4000)


def test_a_grid_built_in_chunks_is_the_same_grid():
    """The build's point-wise queries in chunks (a stop read between them) give the grid
    bit for bit."""
    mesh = trimesh.creation.annulus(0.02, 0.045, 0.06, sections=40)  # not convex
    whole = ObjectSdf.from_mesh(mesh, SdfGridConfig(cell=0.004, near_chunk=10**9,
                                                    inside_chunk=10**9))
    never = StopAfter()
    chunked = ObjectSdf.from_mesh(mesh, SMALL_CHUNKS, should_stop=never)
    assert never.reads > 10
    np.testing.assert_array_equal(chunked.values, whole.values)
    np.testing.assert_array_equal(ObjectSdf.from_mesh(mesh, SdfGridConfig(cell=0.004)).values,
                                  whole.values)


@pytest.mark.parametrize("k", [1, 4, 12])
def test_a_stop_during_the_grid_build_ends_it_at_that_read(k):
    stop = StopAfter(k)
    with pytest.raises(PlannerStopped, match="SDF grid stopped"):
        ObjectSdf.from_mesh(trimesh.creation.box((0.06, 0.08, 0.12)), SMALL_CHUNKS, stop)
    assert stop.reads == k  # read k times: it ended right at the read that said stop
