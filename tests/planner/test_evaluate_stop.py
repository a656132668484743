"""The batch evaluation in chunks with a stop read between them: the same results bit for bit,
and a stop ends it at the read that said so (``PlannerStopped``)."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_frames import SIDE_GRASP, pose  # tests/planner/grasp_frames.py
from stop_counter import StopAfter  # tests/stop_counter.py

from planner.errors import PlannerStopped
from planner.evaluate import EvaluationConfig, ObjectInfo, evaluate_grasps
from planner.parallel import epsilon_many
from planner.quality import QualityConfig


@pytest.fixture(scope="module")
def grasps():
    """120 side grasps around the 35 mm cylinder: palms 0-6 mm off its surface, at heights
    -4..4 cm, all round it, spreads 0-0.6 rad."""
    rng = np.random.default_rng(3)
    n = 120
    theta, z = rng.uniform(0, 2 * np.pi, n), rng.uniform(-0.04, 0.04, n)
    gap = rng.uniform(0.0, 0.006, n)
    X = np.stack([pose(np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0],
                                 [0, 0, 1]]), [0, 0, 0]) @ pose(SIDE_GRASP, [0.0355 + g, 0, h])
                  for t, h, g in zip(theta, z, gap, strict=True)])
    q = np.zeros((n, 7))
    q[:, 0] = rng.uniform(0.0, 0.6, n)
    return X, q


def _same(a, b) -> None:
    np.testing.assert_array_equal(a.q, b.q)
    for name in ("q", "stop_reason", "penetration", "success"):
        np.testing.assert_array_equal(getattr(a.close, name), getattr(b.close, name))
    assert len(a.contacts) == len(b.contacts)
    for x, y in zip(a.contacts, b.contacts, strict=True):
        for name in ("points", "normals", "link", "distance", "tangent_ref"):
            np.testing.assert_array_equal(getattr(x, name), getattr(y, name))
    np.testing.assert_array_equal(a.epsilon, b.epsilon)
    np.testing.assert_array_equal(a.volume, b.volume)
    assert [r.status for r in a.quality] == [r.status for r in b.quality]
    np.testing.assert_array_equal(a.interpenetration_cm3, b.interpenetration_cm3)


@pytest.mark.parametrize("workers", [1, 2])
def test_an_evaluation_in_chunks_gives_the_same_results_bit_for_bit(hand, cylinder, grasps,
                                                                    workers):
    X, q = grasps
    info = ObjectInfo.from_sdf(cylinder)
    quality = QualityConfig(mu=0.5)
    whole = evaluate_grasps(hand, info, X, q, EvaluationConfig(True, workers, chunk=10**6,
                                                               quality=quality))
    assert 10 < int(whole.force_closure.sum()) < len(q)  # contacts, hulls and misses
    assert np.any(whole.interpenetration_cm3 > 0)
    never = StopAfter()
    chunked = evaluate_grasps(hand, info, X, q, EvaluationConfig(True, workers, chunk=16,
                                                                 quality=quality),
                              should_stop=never)
    assert never.reads > 3 * len(q) // 16  # between the chunks of each stage
    _same(chunked, whole)


@pytest.mark.parametrize(("k", "where"), [
    (1, r"evaluation \(close-hand\)"), (5, r"evaluation \(close-hand\)"),
    (9, r"evaluation \(contacts\)"), (17, r"evaluation \(epsilon\)"), (18, "epsilon"),
    (-1, r"evaluation \(interpenetration\)")])
def test_a_stop_during_the_evaluation_ends_it_at_that_read(hand, cylinder, grasps, k, where):
    """120 grasps in chunks of 16: reads 1-8 come before close-hand's chunks, 9-16 before the
    contacts', 17 before epsilon, then epsilon's own and interpenetration's (the last, -1):
    wherever the stop comes, the evaluation ends at that read."""
    X, q = grasps
    info, config = ObjectInfo.from_sdf(cylinder), EvaluationConfig(True, 1, chunk=16)
    if k == -1:
        never = StopAfter()
        evaluate_grasps(hand, info, X, q, config, should_stop=never)
        k = never.reads
    stop = StopAfter(k)
    with pytest.raises(PlannerStopped, match=f"^{where} stopped$"):
        evaluate_grasps(hand, info, X, q, config, should_stop=stop)
    assert stop.reads == k


def test_a_stop_while_the_pool_computes_epsilon_cancels_the_rest(hand, cylinder, grasps):
    X, q = grasps
    info = ObjectInfo.from_sdf(cylinder)
    contacts = evaluate_grasps(hand, info, X, q, EvaluationConfig(True, 1)).contacts
    sets = [(c.points, -c.normals, c.tangent_ref) for c in contacts]
    config = QualityConfig(mu=0.5)
    serial = epsilon_many(sets, info.center_of_mass, info.max_radius, config, workers=1)
    stop = StopAfter(2)  # read every 50 ms of seconds of work (the sets 10 times over)
    with pytest.raises(PlannerStopped, match="epsilon stopped"):
        epsilon_many(sets * 10, info.center_of_mass, info.max_radius, config, workers=2,
                     min_parallel=1, should_stop=stop)
    assert stop.reads == 2
    never = StopAfter()
    pooled = epsilon_many(sets, info.center_of_mass, info.max_radius, config, workers=2,
                          min_parallel=1, should_stop=never)  # the pool still works
    assert [r.epsilon for r in pooled] == [r.epsilon for r in serial]
    assert [r.status for r in pooled] == [r.status for r in serial]
