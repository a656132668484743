"""A unit's Table I step: its grasps come from the trial's registry (a registered stand-in is
what the unit samples), the paper's Table I scores every grasp, the trial-filtered one drops a
grasp whose hand reaches below the table, and the grasps' shapes are counted."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh

from experiment.config import BenchmarkConfig, BenchmarkError, Unit
from experiment.table_one import measure_grasps, true_table_plane
from grasp_data.sampling import ViewGrasps
from grasp_data.views import View
from perception.plane import Plane
from planner.hand import PlannerHand
from trial.evaluation import object_info
from trial.grasp_sources import CandidateSet, MultiFinGanOptions, SaOptions, SourceSpec
from trial.grasp_sources import base as registry

TABLE_Z = 0.0
BOX_HALF_HEIGHT = 0.06  # primitives' box_6x6x12


def _resting(yaw: float, x: float = 0.6) -> np.ndarray:
    """The 6 x 6 x 12 cm box upright on the table (0.5 mm above it, as placements are)."""
    c, s = np.cos(yaw), np.sin(yaw)
    X = np.eye(4)
    X[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    X[:3, 3] = [x, 0.02, TABLE_Z + BOX_HALF_HEIGHT + 5e-4]
    return X


def _grasps() -> tuple[np.ndarray, np.ndarray]:
    """Two grasps of the box (true frame): from above, the palm 4 cm over its top; from the
    side at its foot, the hand's lower half below the table."""
    above, side = np.eye(4), np.eye(4)
    above[:3, :3] = np.diag([1.0, -1.0, -1.0])  # approach (z_H) straight down
    above[:3, 3] = [0.0, 0.0, BOX_HALF_HEIGHT + 0.04]
    side[:3, :3] = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    side[:3, 3] = [-0.075, 0.0, -0.045]  # approach +x at the box's foot
    return np.array([above, side]), np.zeros((2, 7))


@pytest.fixture(scope="module")
def box():
    from station.scenario import ObjectConfig
    from trial.perception_stage import true_object_mesh

    return object_info(true_object_mesh(ObjectConfig(set="primitives", name="box_6x6x12")))


@pytest.fixture(scope="module")
def hand():
    return PlannerHand()


def test_the_trial_filtered_table_one_drops_a_grasp_below_the_table(box, hand):
    from planner.evaluate import EvaluationConfig, evaluate_grasps

    X, q = _grasps()
    views = [View("ok", np.eye(4), _resting(0.4))]
    out = measure_grasps(hand, box, ViewGrasps(X, q, np.zeros(2, dtype=int)), views, TABLE_Z)
    assert out["grasps"] == 2  # the paper's Table I scores both
    paper = evaluate_grasps(hand, box, X, q, EvaluationConfig(close_hand=True, workers=1))
    assert np.all(paper.force_closure)  # both are grasps of the box
    assert out["eps10"] == pytest.approx(float(paper.epsilon.mean()))
    table = out["table"]
    assert (table["grasps"], table["feasible"], table["feasible_share"]) == (2, 1, 0.5)
    plane = true_table_plane(views, [0], TABLE_Z)
    np.testing.assert_allclose(plane, [0.0, 0.0, 1.0, BOX_HALF_HEIGHT + 5e-4], atol=1e-12)
    alone = evaluate_grasps(hand, box, X[:1], q[:1], EvaluationConfig(close_hand=True,
                                                                      workers=1), plane)
    assert table["eps10"] == pytest.approx(float(alone.epsilon[0]))
    assert table["int10_cm3"] == pytest.approx(float(alone.interpenetration_cm3[0]))
    shape = out["shape"]
    assert shape["n"] == 2 and shape["approach"] == [1, 1, 0]  # above, side, below
    assert len(shape["palm_gap_mm"]) == 2 and sum(shape["classes"]) == 2
    assert shape["stats"]["from_above"] == 0.5


def test_no_feasible_grasp_counts_epsilon_zero(box, hand):
    X, q = _grasps()
    views = [View("ok", np.eye(4), _resting(0.0))]
    out = measure_grasps(hand, box, ViewGrasps(X[1:], q[1:], np.zeros(1, dtype=int)), views,
                         TABLE_Z)
    assert out["table"]["feasible"] == 0 and out["table"]["eps10"] == 0.0
    assert out["table"]["int10_cm3"] is None


def test_the_views_must_rest_the_object_alike():
    upright = [View("ok", np.eye(4), _resting(yaw)) for yaw in (0.0, 1.0, -2.0)]
    planes = [true_table_plane(upright, [i], TABLE_Z) for i in range(3)]
    np.testing.assert_allclose(planes[1], planes[0], atol=1e-12)  # yaw: the same plane
    tilted = _resting(0.0)
    tilted[:3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    with pytest.raises(BenchmarkError, match="rest the object differently"):
        true_table_plane([upright[0], View("ok", np.eye(4), tilted)], [0, 1], TABLE_Z)


def _made_views(poses) -> list[View]:
    """Views of the box at ``poses`` (None: a failed view), estimated exactly."""
    views = []
    for X_WO in poses:
        if X_WO is None:
            views.append(View("perception: no object cluster", np.eye(4), _resting(0.0)))
            continue
        view = View("ok", np.eye(4), X_WO, np.zeros((256, 256, 4), np.float32),
                    np.ones((256, 256), bool), completed=trimesh.creation.box((0.06, 0.06, 0.12)),
                    X_WOhat=X_WO.copy(), table_plane=Plane(np.array([0.0, 0.0, 1.0]), -TABLE_Z))
        views.append(view)
    return views


class _Stand_in:
    """A registered source: the two grasps of :func:`_grasps` (the views' estimate is exact,
    so its frame is the true one)."""

    calls: list = []

    def __init__(self, options, context):
        self.options, self.hand = options, context.hand

    def generate(self, obj, table_plane_O=None, view=None) -> CandidateSet:
        _Stand_in.calls.append((self.options, table_plane_O, view))
        X, q = _grasps()
        return CandidateSet(True, "ok", X, q, {}, {"stand_in": True})


@pytest.mark.parametrize("source", ["multifingan", "sa"])
def test_a_units_table_one_samples_with_the_registered_source(monkeypatch, hand, source):
    """The unit's Table I step with the twin's views replaced by made ones and the registry's
    source by a stand-in: the stand-in's grasps are the ones scored (no other code samples)."""
    import grasp_data.views
    from experiment import unit as unit_module

    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    registry._REGISTRY[source] = replace(registry._REGISTRY[source], factory=_Stand_in)
    monkeypatch.setattr(_Stand_in, "calls", [])
    monkeypatch.setattr(unit_module, "_CACHE", {})
    views = iter(_made_views([_resting(0.3), None, _resting(-1.2, 0.65)]))
    monkeypatch.setattr(grasp_data.views, "render_view", lambda *args, **kwargs: next(views))
    config = BenchmarkConfig(sets=("primitives",), views=3, grasps=2,
                             options=(SourceSpec("sa", SaOptions(5)),))
    unit = Unit("primitives", "box_6x6x12", None, 0, source)
    base = unit_module._base_scenario(config, unit)
    quality = unit_module._quality(config, unit, base, None, hand)
    assert quality["status"] == "ok" and quality["views_ok"] == 2
    per_unit = 2 if source == "multifingan" else 1  # views sampled (the warm-up aside)
    assert len(_Stand_in.calls) == 1 + per_unit  # the warm-up, then the unit's own
    assert quality["grasps"] == 2 * per_unit
    assert quality["table"]["feasible"] == per_unit  # the side grasp reaches below the table
    assert quality["shape"]["approach"] == [per_unit, per_unit, 0]
    assert quality["source_metadata"][0] == {"stand_in": True}
    assert all(table is not None and view is not None for _, table, view in _Stand_in.calls)
    # With the unit's options: warmed up with the cheap ones, then SA's 5 iterations or
    # Multi-FinGAN's 2 grasps per view.
    spec = config.table_one_spec(source)
    assert _Stand_in.calls[0][0] == spec.warm_up().options
    assert [options for options, _, _ in _Stand_in.calls[1:]] == [spec.options] * per_unit
    assert spec.options == (SaOptions(5) if source == "sa" else MultiFinGanOptions(grasps=2))
