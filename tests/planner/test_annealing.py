"""The GraspIt!-style simulated-annealing planner: schedule, neighbours, acceptance, energy,
best list, determinism, diversity and force-closure grasps on a box and a cylinder."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh

from planner.annealing import AnnealingConfig, plan_grasps_sa
from planner.annealing_archive import BestList
from planner.annealing_energy import EnergyConfig, force_epsilon, scaling_factor
from planner.annealing_space import (
    SearchSpaceConfig,
    acceptance_probability,
    ingber_step,
    neighbours,
    random_states,
    state_distance,
    state_to_grasp,
    temperature,
)
from planner.evaluate import ObjectInfo
from planner.hand import PlannerHand
from planner.sdf_grid import ObjectSdf
from planner.virtual_contacts import barrett_virtual_contacts

SPACE = SearchSpaceConfig()
# A short run on GraspIt!'s schedule: the same T(k) from k0 = 30 000, fewer iterations.
SHORT = AnnealingConfig(steps=31_200, k0=30_000, chains=8, keep=20, seed=3)


@pytest.fixture(scope="module")
def hand() -> PlannerHand:
    return PlannerHand()


@pytest.fixture(scope="module")
def box() -> ObjectInfo:
    return ObjectInfo.from_sdf(ObjectSdf.from_mesh(trimesh.creation.box((0.06, 0.06, 0.12))))


@pytest.fixture(scope="module")
def cylinder() -> ObjectInfo:
    mesh = trimesh.creation.cylinder(0.035, 0.12, sections=64)
    return ObjectInfo.from_sdf(ObjectSdf.from_mesh(mesh))


@pytest.fixture(scope="module")
def box_run(hand, box):
    return plan_grasps_sa(hand, box, SHORT)


def test_schedule_matches_graspit_formula():
    for k in (30_000, 70_000):
        expected = 1.0e6 * np.exp(-7.0 * k ** (1.0 / 8.0))
        assert temperature(k, 1.0e6, 7.0, 8.0) == pytest.approx(expected, rel=1e-12)
    assert temperature(30_000, 1e6, 7.0, 8.0) == pytest.approx(9.30e-6, rel=1e-2)
    assert temperature(70_000, 1e6, 7.0, 8.0) == pytest.approx(5.49e-7, rel=1e-2)
    assert temperature(70_000, 1e6, 7.0, 8.0) < temperature(30_000, 1e6, 7.0, 8.0)


def test_ingber_neighbour_bounded_and_concentrated_when_cold():
    u = np.random.default_rng(0).random(200_000)
    for T in (1.0, 1e-2, 1e-6):
        y = ingber_step(u, T)
        assert np.all(np.abs(y) <= 1.0 + 1e-12)
    hot, cold = np.abs(ingber_step(u, 1.0)), np.abs(ingber_step(u, 1e-6))
    assert np.median(cold) < 1e-2 < np.median(hot)
    assert np.mean(cold < 1e-3) > 0.5
    assert abs(np.mean(np.sign(ingber_step(u, 1e-6)))) < 0.02  # symmetric
    states = random_states(500, SPACE, np.random.default_rng(1))
    moved = neighbours(states, 1e-6, SPACE, np.random.default_rng(2))
    assert np.all((moved >= SPACE.lo) & (moved <= SPACE.hi))
    step = np.abs(moved - states)
    step[:, 4] = np.minimum(step[:, 4], 2 * np.pi - step[:, 4])  # phi wraps
    assert np.all(step <= np.asarray(SPACE.max_jump) + 1e-12)


def test_metropolis_acceptance():
    T, adj = 1e-6, 1e-6
    assert acceptance_probability(5.0, 1.0, T, adj) == 1.0
    assert acceptance_probability(1.0, 2.0, T, adj) == pytest.approx(np.exp(-1.0))
    assert acceptance_probability(1.0, 1e4, T, adj) < 1e-100
    assert acceptance_probability(1.0, np.inf, T, adj) == 0.0
    p = acceptance_probability(np.zeros(3), np.array([1.0, 2.0, 4.0]), T, adj)
    assert np.all(np.diff(p) < 0)


def test_scaling_factor_and_force_epsilon():
    cfg = EnergyConfig()
    sf = scaling_factor(np.array([0.0, 25.0, 49.0, 60.0, 0.0]),
                        np.array([1.0, 1.0, 1.0, 1.0, 0.6]), cfg)
    assert sf == pytest.approx([2.0, 1.0, 1.0 + np.cos(np.pi * 49 / 50), 0.0, 0.0])
    ring = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.0]])
    assert force_epsilon(ring) == pytest.approx(1 / np.sqrt(3))
    assert force_epsilon(2 * ring) == pytest.approx(2 / np.sqrt(3))  # scaling = sf weighting
    assert force_epsilon(ring[[0, 2, 4, 5, 3]] + [2.0, 0, 0]) == 0.0


def test_virtual_contacts_on_pads_and_palm(hand):
    vc = barrett_virtual_contacts(hand)
    assert 16 <= len(vc) <= 19
    X, q = state_to_grasp(np.array([[0, 0, 0, 0, 0, 0, 0, -2.0]]), np.zeros(3), hand, SPACE)
    points, normals, _ = vc.pose(hand.link_poses(X, q))
    palm = [i for i, n in enumerate(vc.names) if n.startswith("palm")]
    assert np.allclose(points[0, palm, 2], 0.0) and np.allclose(normals[0, palm], [0, 0, 1])
    assert np.allclose(np.linalg.norm(normals, axis=2), 1.0)


def test_state_to_grasp_origin_and_limits(hand):
    X, q = state_to_grasp(np.array([[0.01, 0.02, 0.03, 0, 0, 0, 0, 0], [0, 0, 0, 1, 2, 3, 4, 4]]),
                          np.array([1.0, 0, 0]), hand, SPACE)
    assert np.allclose(X[0, :3, 3], [1.01, 0.02, 0.03]) and np.allclose(X[0, :3, :3], np.eye(3))
    assert np.allclose(q[0, :4], [1.13, 0.79, 0.79, 0.79])
    assert np.allclose(q[0, 4:], 0.79 * hand.distal_coupling)
    assert np.all((q >= hand.q_lower - 1e-12) & (q <= hand.q_upper + 1e-12))
    assert np.allclose(X[1, :3, :3] @ X[1, :3, :3].T, np.eye(3))


def test_best_list_keeps_unique_best():
    best = BestList(3, 0.2, SPACE)
    a = np.zeros(8)
    assert best.offer(a, 1.0, 0)
    assert not best.offer(a + 0.01, 2.0, 1)  # close and worse
    assert best.offer(a + 0.01, 0.5, 2) and len(best) == 1  # close and better: replaces
    far = [np.array([0.2 * i, 0, 0, 0, 0, 0, 0, 0]) for i in (1, 2, 3)]
    for i, s in enumerate(far):
        best.offer(s, -float(i), 3)
    assert len(best) == 3 and np.all(np.diff(best.energies) >= 0)
    d = state_distance(best.states[:, None], best.states[None], SPACE)
    assert np.all(d[~np.eye(3, dtype=bool)] >= 0.2)


def test_deterministic_for_a_seed(hand, box, box_run):
    cfg = AnnealingConfig(steps=30_150, k0=30_000, chains=4, seed=3, evaluate=False)
    a, b = plan_grasps_sa(hand, box, cfg), plan_grasps_sa(hand, box, cfg)
    assert np.array_equal(a.states, b.states) and np.array_equal(a.energies, b.energies)
    c = plan_grasps_sa(hand, box, AnnealingConfig(steps=30_150, k0=30_000, chains=4, seed=4,
                                                  evaluate=False))
    assert not np.array_equal(a.states, c.states)


def test_a_stop_ends_the_search_after_the_block_it_was_asked_in(hand, box):
    steps = []
    cfg = AnnealingConfig(steps=31_000, k0=30_000, chains=4, seed=3, evaluate=False,
                          progress_every=100)
    result = plan_grasps_sa(hand, box, cfg, lambda k, best: steps.append(k),
                            should_stop=lambda: len(steps) >= 2)
    assert result.status == "stopped" and len(result.X_OH) == 0
    assert steps == [30_100, 30_200]  # two blocks of 100 of the 1000 steps, then no more
    full = plan_grasps_sa(hand, box, cfg, should_stop=lambda: False)
    assert full.status != "stopped"


def test_the_kept_grasps_do_not_depend_on_the_blocks(hand, box):
    """The blocks between reads of ``should_stop`` (the sa source's 200 per schedule) change
    nothing: the steps and the kernel's draws run on across them."""
    cfg = AnnealingConfig(steps=30_600, k0=30_000, chains=4, seed=3, evaluate=False)
    one, *others = [plan_grasps_sa(hand, box, replace(cfg, progress_every=n))
                    for n in (600, 150, 37)]
    assert len(one.states) > 1 and one.jumps > 0
    for other in others:
        assert np.array_equal(other.states, one.states)
        assert np.array_equal(other.energies, one.energies)
        assert np.array_equal(other.found_at_step, one.found_at_step)
        assert (other.jumps, other.failed, other.hulls) == (one.jumps, one.failed, one.hulls)


def test_returned_states_diverse_and_typed(box_run):
    r = box_run
    assert 1 <= len(r.states) <= SHORT.keep and r.iterations == SHORT.steps - SHORT.k0
    d = state_distance(r.states[:, None], r.states[None], SPACE)
    assert np.all(d[~np.eye(len(r.states), dtype=bool)] >= SHORT.min_distance)
    assert np.all(np.diff(r.energies) >= 0)
    assert r.X_OH.shape == (len(r.states), 4, 4) and r.q.shape == r.q_pregrasp.shape
    assert set(r.timings) >= {"anneal", "evaluate", "total"}


def test_finds_force_closure_on_box(box_run):
    assert box_run.status == "ok" and box_run.evaluation.force_closure.sum() >= 1
    assert np.all(box_run.evaluation.epsilon[box_run.evaluation.force_closure] > 0)


def test_finds_force_closure_on_cylinder(hand, cylinder):
    steps = []
    r = plan_grasps_sa(hand, cylinder, SHORT, progress=lambda k, e: steps.append(k))
    assert r.status == "ok" and r.evaluation.force_closure.sum() >= 1
    assert steps[-1] == SHORT.steps and steps[0] == SHORT.k0 + SHORT.progress_every


def test_table_plane_keeps_every_kept_hand_above_it(hand, box, box_run):
    """The table 6 cm below the box centre (its bottom face): no kept state reaches below it,
    while without the table some do (grasps from underneath)."""
    plane = (0.0, 0.0, 1.0, 0.06)
    config = AnnealingConfig(steps=30_600, k0=30_000, chains=8, keep=20, seed=3,
                             table_plane=plane, evaluate=False)
    result = plan_grasps_sa(hand, box, config)
    assert len(result.X_OH) > 0

    def lowest(run):
        points = hand.surface_points(hand.link_poses(run.X_OH, run.q_pregrasp))
        return points[..., 2].min(axis=1) + plane[3]

    assert lowest(result).min() >= -0.01  # legality samples every 1 cm, surface finer
    assert lowest(box_run).min() < -0.02
