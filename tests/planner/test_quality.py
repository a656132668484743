"""Ferrari-Canny epsilon: analytic cases, an independent computation, invariances."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import HalfspaceIntersection
from scipy.spatial.transform import Rotation

from planner.errors import GraspInputError
from planner.quality import QualityConfig, contact_wrenches, epsilon_quality

TETRA = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3)


def sphere_contacts(directions: np.ndarray, radius: float = 1.0):
    """Contacts on a sphere at the origin; normals point into the sphere."""
    d = directions / np.linalg.norm(directions, axis=1, keepdims=True)
    return radius * d, -d


def epsilon_by_polar_dual(wrenches: np.ndarray) -> float:
    """Independent epsilon, for an origin strictly inside conv(W).

    The polar set P = {u : W u <= 1} is a polytope whose vertices v_k are the facets of conv(W)
    scaled to normal/offset, facet distance 1/|v_k|. So epsilon = 1 / max_k |v_k|. The vertices
    come from a halfspace intersection, not from the hull of W.
    """
    halfspaces = np.hstack([wrenches, -np.ones((len(wrenches), 1))])
    vertices = HalfspaceIntersection(halfspaces, np.zeros(6)).intersections
    return 1.0 / np.max(np.linalg.norm(vertices, axis=1))


def independent_wrenches(points, normals, center, max_radius, mu, n_edges, references):
    """Edge wrenches built without the project's code: each pyramid edge is the vector
    ``n + mu t`` (``t`` the unit tangent along the reference projected on the tangent plane)
    turned about the normal by Rodrigues' formula, torques ``(p - c) x f`` scaled by
    ``1 / max_radius``, one contact at a time."""
    rows = []
    for p, n, ref in zip(points, normals, references, strict=True):
        n = n / np.linalg.norm(n)
        t = ref - np.dot(ref, n) * n
        t /= np.linalg.norm(t)
        edge = n + mu * t
        for k in range(n_edges):
            a = 2 * np.pi * k / n_edges
            f = (edge * np.cos(a) + np.cross(n, edge) * np.sin(a)
                 + n * np.dot(n, edge) * (1 - np.cos(a)))
            rows.append(np.concatenate([f, np.cross(p - center, f) / max_radius]))
    return np.array(rows)


def test_frictionless_antipodal_pair_has_zero_epsilon():
    """Two opposed frictionless forces span one force direction and no torque: rank 1 << 6."""
    p, n = sphere_contacts(np.array([[1.0, 0, 0], [-1.0, 0, 0]]))
    result = epsilon_quality(p, n, np.zeros(3), 1.0, QualityConfig(mu=0.0))
    assert result.epsilon == 0.0 and not result.force_closure
    assert result.status == "rank_deficient"


def test_frictional_antipodal_pair_cannot_resist_torsion():
    """With friction the pair spans all forces, but every force passes through the contact line
    (the x axis), so no torque about x exists: the wrench set has rank 5 and epsilon is 0."""
    p, n = sphere_contacts(np.array([[1.0, 0, 0], [-1.0, 0, 0]]))
    w = contact_wrenches(p, n, np.zeros(3), 1.0)
    assert np.allclose(w[:, 3], 0.0)
    result = epsilon_quality(p, n, np.zeros(3), 1.0)
    assert result.epsilon == 0.0 and result.status == "rank_deficient"


def test_tetrahedral_grasp_matches_independent_value():
    """Four contacts at the vertices of a regular tetrahedron with mu = 0.5 are force closure;
    epsilon equals the polar-dual computation, and is the same for any rotation of the set."""
    config = QualityConfig(mu=0.5)
    p, n = sphere_contacts(TETRA)
    ref = np.tile([0.3, -0.2, 0.9], (4, 1))
    result = epsilon_quality(p, n, np.zeros(3), 1.0, config, tangents=ref)
    expected = epsilon_by_polar_dual(independent_wrenches(p, n, np.zeros(3), 1.0, 0.5, 8, ref))
    assert result.force_closure and result.status == "ok"
    assert result.epsilon == pytest.approx(expected, rel=1e-9)
    with_volume = epsilon_quality(p, n, np.zeros(3), 1.0, QualityConfig(mu=0.5, volume=True),
                                  tangents=ref)
    assert with_volume.epsilon == pytest.approx(expected, rel=1e-9)
    assert 0.0 < result.epsilon < 1.0 and with_volume.volume > 0
    assert np.isnan(result.volume)  # the inner method does not build the whole hull


def test_symmetric_three_finger_grasp_matches_independent_value():
    """Three contacts 120 degrees apart on the equator plus one at the pole, mu = 0.4, on a
    4 cm sphere whose centre of mass is off the centre (so the torque scale and the centre
    both matter)."""
    a = 2 * np.pi * np.arange(3) / 3
    dirs = np.vstack([np.c_[np.cos(a), np.sin(a), np.zeros(3)], [[0, 0, 1]]])
    p, n = sphere_contacts(dirs, radius=0.04)
    com, ref = np.array([0.004, -0.002, 0.003]), np.tile([0.0, 0.0, 1.0], (4, 1))
    ref[3] = [1.0, 0.0, 0.0]
    result = epsilon_quality(p, n, com, 0.05, QualityConfig(mu=0.4), tangents=ref)
    wrenches = independent_wrenches(p, n, com, 0.05, 0.4, 8, ref)
    assert result.force_closure
    assert result.epsilon == pytest.approx(epsilon_by_polar_dual(wrenches), rel=1e-9)
    np.testing.assert_allclose(np.sort(contact_wrenches(p, n, com, 0.05, QualityConfig(mu=0.4),
                                                        ref), axis=0),
                               np.sort(wrenches, axis=0), atol=1e-12)


def test_invariant_under_rigid_motion_and_scale(rng):
    """Pyramids oriented by directions that move with the grasp (as the hand links' axes do)."""
    p, n = sphere_contacts(TETRA + 0.1 * rng.standard_normal(TETRA.shape))
    ref = rng.standard_normal(p.shape)
    config = QualityConfig(volume=True)
    base = epsilon_quality(p, n, np.zeros(3), 1.0, config, tangents=ref)
    R = Rotation.random(random_state=3).as_matrix()
    t = np.array([0.3, -1.0, 2.0])
    moved = epsilon_quality(p @ R.T + t, n @ R.T, t, 1.0, config, tangents=ref @ R.T)
    scaled = epsilon_quality(2.5 * p, n, np.zeros(3), 2.5, tangents=ref)
    assert moved.epsilon == pytest.approx(base.epsilon, rel=1e-9)
    assert moved.volume == pytest.approx(base.volume, rel=1e-9)
    assert scaled.epsilon == pytest.approx(base.epsilon, rel=1e-9)


def test_epsilon_non_decreasing_in_mu():
    p, n = sphere_contacts(TETRA)
    values = [epsilon_quality(p, n, np.zeros(3), 1.0, QualityConfig(mu=mu)).epsilon
              for mu in (0.0, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0)]
    assert all(b >= a - 1e-12 for a, b in zip(values, values[1:], strict=False))
    assert values[-1] > values[1] > 0.0


def test_contacts_all_on_one_side_are_not_force_closure():
    """Contacts on one hemisphere, all pushing the same way: the origin is outside the hull."""
    p, n = sphere_contacts(np.array([[0.2, 0.1, 1], [-0.2, 0.1, 1], [0.0, -0.2, 1],
                                     [0.1, 0.0, 1]]))
    for method in ("inner", "hull"):
        result = epsilon_quality(p, n, np.zeros(3), 1.0, QualityConfig(method=method))
        assert result.epsilon == 0.0 and result.status == "not_force_closure"
    assert epsilon_quality(p, n, np.zeros(3), 1.0, QualityConfig(volume=True)).volume > 0


@pytest.mark.parametrize("n_contacts", [3, 4, 6, 9, 14])
def test_inner_method_equals_the_reference_hull(rng, n_contacts):
    """The default (inner) epsilon equals the full-hull reference to 1e-6 relative (1e-9
    absolute near zero) and gives the same force-closure verdict, on random contact sets of
    every kind: clustered on a cap (mostly not force closure) and spread (mostly closure)."""
    verdicts = []
    for trial in range(40):
        spread = 0.3 if trial % 2 else 2.0
        d = np.array([0.0, 0.0, 1.0]) + spread * rng.standard_normal((n_contacts, 3))
        p, n = sphere_contacts(d, radius=0.04)
        p = p * rng.uniform(0.6, 1.4, (n_contacts, 1))  # not a sphere: torques matter
        com = 0.005 * rng.standard_normal(3)
        ref = rng.standard_normal((n_contacts, 3))
        mu = rng.uniform(0.2, 1.0)
        fast = epsilon_quality(p, n, com, 0.06, QualityConfig(mu=mu), tangents=ref)
        exact = epsilon_quality(p, n, com, 0.06, QualityConfig(mu=mu, method="hull"),
                                tangents=ref)
        assert fast.epsilon == pytest.approx(exact.epsilon, rel=1e-6, abs=1e-9)
        assert fast.force_closure == exact.force_closure or exact.epsilon < 1e-9
        verdicts.append(exact.force_closure)
    assert 0 < sum(verdicts) < len(verdicts) or n_contacts >= 9  # both kinds were tried


def test_degenerate_and_bad_input():
    assert epsilon_quality(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(3), 1.0).status == (
        "too_few_contacts")
    assert epsilon_quality([[1, 0, 0]], [[-1, 0, 0]], np.zeros(3), 1.0).status == (
        "too_few_contacts")
    with pytest.raises(GraspInputError, match="N x 3"):
        epsilon_quality(np.zeros((2, 3)), np.zeros((3, 3)), np.zeros(3), 1.0)
    with pytest.raises(GraspInputError, match="NaN"):
        epsilon_quality([[np.nan, 0, 0], [1, 0, 0]], [[1, 0, 0], [-1, 0, 0]], np.zeros(3), 1.0)
    with pytest.raises(GraspInputError, match="unit"):
        epsilon_quality([[1, 0, 0], [-1, 0, 0]], [[2, 0, 0], [1, 0, 0]], np.zeros(3), 1.0)
    with pytest.raises(GraspInputError, match="mu"):
        QualityConfig(mu=-0.1)


def test_origin_separation_screen_is_exact(rng):
    """Every set the screen certifies is not force closure by the reference hull, and it
    certifies the obvious ones (all contacts pushing the same way)."""
    from planner.quality import separated_from_origin

    sets, verdicts = [], []
    for trial in range(120):
        n = int(rng.integers(2, 8))
        spread = (0.2, 0.6, 2.0)[trial % 3]
        p, nrm = sphere_contacts(np.array([0.0, 0.0, 1.0]) + spread * rng.standard_normal((n, 3)),
                                 radius=0.04)
        mu = rng.uniform(0.2, 1.0)
        sets.append(contact_wrenches(p, nrm, np.zeros(3), 0.05, QualityConfig(mu=mu)))
        verdicts.append(epsilon_quality(p, nrm, np.zeros(3), 0.05,
                                        QualityConfig(mu=mu, method="hull")).force_closure)
    certified = separated_from_origin(sets, iterations=64)
    assert not np.any(certified & np.array(verdicts))  # never a force-closure set
    assert certified.sum() >= 0.5 * (~np.array(verdicts)).sum()  # and most of the others
    p, n = sphere_contacts(np.array([[0.2, 0.1, 1], [-0.2, 0.1, 1], [0.0, -0.2, 1.0]]))
    assert separated_from_origin([contact_wrenches(p, n, np.zeros(3), 1.0)])[0]


def test_epsilon_many_with_the_screen_equals_one_by_one(rng):
    from planner.parallel import epsilon_many

    sets = []
    for trial in range(80):
        n = int(rng.integers(1, 7))
        spread = (0.3, 2.0)[trial % 2]
        p, nrm = sphere_contacts(np.array([0.0, 0.0, 1.0]) + spread * rng.standard_normal((n, 3)),
                                 radius=0.04)
        sets.append((p, nrm, rng.standard_normal((n, 3))))
    config = QualityConfig()
    fast = epsilon_many(sets, np.zeros(3), 0.05, config, workers=1, screen=True)
    single = [epsilon_quality(p, n, np.zeros(3), 0.05, config, t) for p, n, t in sets]
    assert [r.status for r in fast] == [r.status for r in single]
    np.testing.assert_allclose([r.epsilon for r in fast], [r.epsilon for r in single],
                               rtol=1e-6, atol=1e-9)
