"""The compiled annealing loop against its numpy reference: SDF sampling, kinematics, legality,
energy (with qhull's epsilon), the hull epsilon itself, and neighbours that stay in range."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from planner import annealing_kernel as kernel
from planner.annealing import AnnealingConfig, _Kernel, _start_states
from planner.annealing_energy import GuidedPotentialEnergy, force_epsilon
from planner.annealing_space import SearchSpaceConfig, random_states, state_to_grasp
from planner.evaluate import ObjectInfo
from planner.sdf_grid import ObjectSdf
from planner.sdf_kernel import sample_points
from planner.virtual_contacts import barrett_virtual_contacts


@pytest.fixture(scope="module")
def mug_like() -> ObjectInfo:
    """A box and a cylinder fused: flat faces, a curved side and concave corners."""
    mesh = trimesh.boolean.union([trimesh.creation.box((0.05, 0.08, 0.1)),
                                  trimesh.creation.cylinder(0.03, 0.14, sections=48)],
                                 engine="manifold")
    return ObjectInfo.from_sdf(ObjectSdf.from_mesh(mesh))


def _near_states(obj: ObjectInfo, n: int, seed: int) -> np.ndarray:
    """States whose palm is within ~12 cm of the object's centre (many legal, many touching)."""
    rng = np.random.default_rng(seed)
    states = random_states(n, SearchSpaceConfig(), rng)
    states[:, :3] = rng.uniform(-0.12, 0.12, (n, 3))
    return states


def _reference_legal(hand, obj, config, states):
    X, q = state_to_grasp(states, obj.center_of_mass, hand, config.space)
    poses = hand.link_poses(X, q)
    d = []
    for li in range(len(hand.link_names)):
        pts = hand.link_samples(li, config.collision_spacing)
        world = pts @ poses[:, li, :3, :3].transpose(0, 2, 1) + poses[:, li, None, :3, 3]
        d.append(obj.sdf.distance(world.reshape(-1, 3)).reshape(len(states), -1))
    depth = np.concatenate(d, axis=1).min(axis=1)
    return depth, poses


def test_sdf_sampling_matches_object_sdf(hand, mug_like):
    sdf = mug_like.sdf
    run = _Kernel(hand, mug_like, AnnealingConfig())
    grid = run.model_args[17]
    rng = np.random.default_rng(0)
    points = rng.uniform(sdf.origin - 0.05, sdf.origin + (sdf.shape - 1) * sdf.spacing + 0.05,
                         (5000, 3))
    out = sample_points(grid, sdf.origin, sdf.spacing, points)
    d_ref, g_ref = sdf.distance_gradient(points)
    # The reference interpolates in float32; the kernel in float64.
    np.testing.assert_allclose(out[:, 0], d_ref, atol=2e-6)
    np.testing.assert_allclose(out[:, 1:], g_ref, atol=2e-5)


def test_legality_and_energy_match_numpy_reference(hand, mug_like):
    config = AnnealingConfig()
    run = _Kernel(hand, mug_like, config)
    # Random states near the object, and the jumps of a cold stretch of annealing (many of
    # them force-closure states, the ones whose epsilon the hull decides).
    start, start_e = _start_states(run, config, np.random.default_rng(4))
    kernel.seed(4)
    jumped = run.run(start, start_e, 60_000, 61_500)[0]
    states = np.vstack([_near_states(mug_like, 3000, 1), jumped])
    legal, energy = run.score(states)
    depth, poses = _reference_legal(hand, mug_like, config, states)
    decided = np.abs(depth) > 1e-6  # leave out samples that sit on the surface to rounding
    assert np.array_equal(legal[decided], (depth >= 0)[decided])
    assert 0.2 < legal[:3000].mean() < 0.95 and np.all(legal[3000:])
    reference = GuidedPotentialEnergy(mug_like.sdf, config.energy)(
        *barrett_virtual_contacts(hand, config.contacts).pose(poses[legal]))
    e = energy[legal]
    fc = reference.force_closure
    assert fc.sum() >= 5 and (~fc).sum() >= 100
    np.testing.assert_allclose(e[~fc], reference.energy[~fc], rtol=1e-4, atol=1e-3)
    # float64 against float32 gradients: tiny epsilons differ by up to ~1e-6 absolute
    np.testing.assert_allclose(e[fc], reference.energy[fc], rtol=1e-3, atol=1e-5)
    assert np.array_equal(e < 0, fc)
    assert np.all(np.isinf(energy[~legal]))


def _pyramids(rng, contacts, flat=1.0):
    out = []
    for _ in range(contacts):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        t1 = np.cross(n, [1.0, 0.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        a = 2 * np.pi * np.arange(8) / 8
        out.append(rng.uniform(0.3, 2.0) * (n + 0.5 * np.cos(a)[:, None] * t1
                                             + 0.5 * np.sin(a)[:, None] * t2))
    P = np.vstack(out)
    P[:, 2] *= flat
    return P


def test_hull_epsilon_equals_qhull():
    rng = np.random.default_rng(2)
    cases = [rng.normal(size=(int(rng.integers(4, 130)), 3)) + 0.3 * rng.normal(size=3)
             for _ in range(300)]
    cases += [_pyramids(rng, int(rng.integers(2, 17))) for _ in range(300)]
    cases += [np.vstack([p, p[:8]]) for p in (_pyramids(rng, 4) for _ in range(100))]
    cases += [_pyramids(rng, 3, flat=1e-3) for _ in range(100)]
    closure = 0
    for P in cases:
        expected = force_epsilon(P, 1e-12)
        assert kernel.hull_epsilon(P, 1e-12) == pytest.approx(expected, abs=1e-9)
        closure += expected > 0
    assert 100 < closure < len(cases) - 100
    flat = np.c_[rng.normal(size=(20, 2)), np.zeros(20)]
    assert kernel.hull_epsilon(flat, 1e-12) == 0.0
    assert kernel.hull_epsilon(np.ones((3, 3)), 1e-12) == 0.0


def test_neighbours_stay_in_range_and_wrap():
    space = SearchSpaceConfig()
    kernel.seed(5)
    base = space.hi.copy()  # on the upper bounds: half the raw draws would leave the range
    out = np.empty(8)
    seen = []
    for T in (1.0, 1e-3, 1e-6):
        for _ in range(2000):
            kernel._neighbour(base, T, space.lo, space.hi, np.asarray(space.max_jump),
                              np.asarray(space.circular), space.max_redraws, out)
            assert np.all(out >= space.lo) and np.all(out <= space.hi)
            seen.append(out.copy())
    seen = np.array(seen)
    assert np.any(seen[:2000, 4] < 0)  # phi (circular) wrapped round from +pi
    step = np.abs(seen - base) / np.asarray(space.max_jump)
    step[:, 4] = np.minimum(step[:, 4], 2 * np.pi / space.max_jump[4] - step[:, 4])
    assert np.all(step <= 1.0 + 1e-12)
    hot, cold = np.median(step[:2000], axis=0), np.median(step[4000:], axis=0)
    assert np.all(cold < 1e-2) and np.all(hot > 1e-2)
