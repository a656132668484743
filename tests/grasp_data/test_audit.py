"""The physics audit of the grasp data (``grasp_data.audit``, ``apps/audit_grasp_data.py``):
the stratified draw is deterministic, nested and covers every stratum; the audit's source puts
the data's grasp (true frame O) into the oracle's frame."""

from __future__ import annotations

from collections import Counter

import numpy as np

from grasp_data.audit_draw import AuditGrasp, stratified_draw
from grasp_data.audit_source import DataGraspSource, fit_frame


def _grasp(obj: str, i: int, c: int, approach: int, eps: float = 0.05) -> AuditGrasp:
    return AuditGrasp(obj, "egad", obj, i, c, approach, eps, i % 2 == 0, "sampler", 0,
                      np.eye(4), np.eye(4), np.zeros(7), f"{obj}{i}")


def _catalogue() -> list[AuditGrasp]:
    """Strata of 1 to 12 grasps over 1 to 3 objects."""
    out = []
    for c, approach, objects, per in ((0, 0, 1, 1), (0, 1, 2, 3), (4, 0, 3, 4), (6, 0, 3, 2),
                                      (6, 1, 1, 5)):
        for k in range(objects):
            out += [_grasp(f"o{k}", 100 * c + 10 * approach + j, c, approach)
                    for j in range(per)]
    return out


def test_the_stratified_draw_is_deterministic_nested_and_covers_every_stratum():
    catalogue = _catalogue()
    strata = {g.stratum for g in catalogue}
    keys = [g.key for g in stratified_draw(catalogue, 9, np.random.default_rng(4))]
    assert keys == [g.key for g in stratified_draw(catalogue, 9, np.random.default_rng(4))]
    assert keys != [g.key for g in stratified_draw(catalogue, 9, np.random.default_rng(5))]
    first = stratified_draw(catalogue, len(strata), np.random.default_rng(4))
    assert {g.stratum for g in first} == strata  # one of each
    longer = stratified_draw(catalogue, 20, np.random.default_rng(4))
    assert [g.key for g in longer[:9]] == keys  # a larger draw extends a smaller one
    counts = Counter(g.stratum for g in longer)
    full = [s for s in strata if counts[s] < Counter(g.stratum for g in catalogue)[s]]
    assert max(counts[s] for s in full) - min(counts[s] for s in full) <= 1
    # Within a stratum the objects take turns: 3 of (4, 0)'s 12 grasps hit its 3 objects.
    assert {g.object for g in [h for h in longer if h.stratum == (4, 0)][:3]} == \
        {"o0", "o1", "o2"}
    everything = stratified_draw(catalogue, 10_000, np.random.default_rng(0))
    assert sorted(g.key for g in everything) == sorted(g.key for g in catalogue)


def _placed_box(X_WO: np.ndarray):
    """The box's true mesh (O) and the oracle's view of it placed at X_WO (world-aligned
    frame at its centroid, ``trial.perception_stage.oracle_estimate``)."""
    from types import SimpleNamespace

    from objects.primitives import primitive_mesh, primitive_spec

    mesh = primitive_mesh(primitive_spec("box_6x6x12"))
    placed = np.asarray(mesh.vertices) @ X_WO[:3, :3].T + X_WO[:3, 3]
    centre = placed.mean(axis=0)  # any origin will do: the fit finds it
    X_WOhat = np.eye(4)
    X_WOhat[:3, 3] = centre
    return mesh, SimpleNamespace(sdf=SimpleNamespace(mesh=SimpleNamespace(
        vertices=placed - centre))), X_WOhat


def test_the_source_hands_on_the_grasp_in_the_oracles_frame():
    from pydrake.math import RigidTransform, RollPitchYaw

    X_WO = RigidTransform(RollPitchYaw(0.3, -0.2, 2.1), [0.6, 0.05, 0.04]).GetAsMatrix4()
    mesh, obj, X_WOhat = _placed_box(X_WO)
    X_OH = RigidTransform(RollPitchYaw(np.pi, 0.1, 0.4), [0.01, 0.0, 0.13]).GetAsMatrix4()
    q = np.array([0.2, 0.9, 0.9, 0.9, 0.3, 0.3, 0.3])
    hand = object()  # not used by generate
    out = DataGraspSource(X_OH, q, mesh.vertices, 0.1, hand).generate(obj)
    assert out.success and out.X_OH.shape == (1, 4, 4)
    np.testing.assert_allclose(X_WOhat @ out.X_OH[0], X_WO @ X_OH, atol=1e-9)
    np.testing.assert_allclose(out.q_pregrasp[0, :4], [0.2, 0.8, 0.8, 0.8])  # opened by 0.1
    assert out.close_from_pregrasp and out.preshape_openings[0] == 0.0
    # A mesh that is not the true one moved rigidly is a failed stage, not a guessed frame.
    scaled = DataGraspSource(X_OH, q, 1.01 * mesh.vertices, 0.1, hand).generate(obj)
    assert not scaled.success and "not the true mesh" in scaled.status
    other = DataGraspSource(X_OH, q, mesh.vertices[:-1], 0.1, hand).generate(obj)
    assert not other.success and "vertices" in other.status
    X, residual = fit_frame(mesh.vertices, mesh.vertices @ X_WO[:3, :3].T + X_WO[:3, 3])
    np.testing.assert_allclose(X, X_WO, atol=1e-12)
    assert residual < 1e-12
