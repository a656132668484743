"""grasp_data.sampling: the grasps on rendered views come from the trial's own registry, given
what a trial gives a source (the completed mesh's ObjectInfo, the view's table plane raised by
the trial's clearance, the SourceView), per view or on the first view only, in the true frame."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh

from grasp_data.errors import GraspDataError
from grasp_data.sampling import ViewSampler, view_seed
from grasp_data.views import View
from perception.plane import Plane
from trial.evaluation import table_plane_in_object
from trial.grasp_sources import CandidateSet, MultiFinGanOptions, SaOptions, SourceSpec
from trial.grasp_sources import base as registry
from trial.run import TrialConfig


def _pose(x: float, yaw: float, z: float = 0.0605) -> np.ndarray:
    X = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    X[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    X[:3, 3] = [x, 0.05, z]
    return X


def fake_views() -> list[View]:
    """Three views of a 6 x 6 x 12 cm box: 0 and 2 usable (each estimate a few mm off the true
    pose), 1 failed."""
    views = []
    for i, status in enumerate(("ok", "perception: no object cluster", "ok")):
        X_WO = _pose(0.55 + 0.02 * i, 0.3 * i)
        view = View(status, np.eye(4), X_WO)
        if status == "ok":
            X_WOhat = np.eye(4)
            X_WOhat[:3, 3] = X_WO[:3, 3] + [0.004, -0.003, 0.002 * i]
            view.crop = np.full((256, 256, 4), 0.1 * i, np.float32)
            view.crop_mask = np.ones((256, 256), bool)
            view.completed = trimesh.creation.box((0.06, 0.06, 0.12))
            view.X_WOhat = X_WOhat
            view.table_plane = Plane(np.array([0.0, 0.0, 1.0]), -0.001 * i)
        views.append(view)
    return views


class Recorder:
    """A registered source that records what it is given and returns one marked grasp."""

    made: list = []
    calls: list = []

    def __init__(self, options, context):
        self.options, self.context, self.hand = options, context, context.hand
        Recorder.made.append((options, context))

    def generate(self, obj, table_plane_O=None, view=None) -> CandidateSet:
        Recorder.calls.append((self.options, self.context, obj, table_plane_O, view))
        X = np.eye(4)[None].copy()
        X[0, :3, 3] = [0.0, 0.0, 0.2]
        return CandidateSet(True, "ok", X, np.full((1, 7), 0.1), {"volume": 0.25},
                            {"seed": self.context.seed})


@pytest.fixture
def recorder(monkeypatch):
    """The factories of the registry's ``multifingan`` and ``sa`` replaced by
    :class:`Recorder` (their options and whether they need the view kept)."""
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    for name in ("multifingan", "sa"):
        registry._REGISTRY[name] = replace(registry._REGISTRY[name], factory=Recorder)
    monkeypatch.setattr(Recorder, "made", [])
    monkeypatch.setattr(Recorder, "calls", [])
    return Recorder


def test_a_learned_source_is_the_registrys_on_every_usable_view(recorder):
    views = fake_views()
    spec = SourceSpec("multifingan", MultiFinGanOptions(checkpoint="some.pt", grasps=7))
    sampler = ViewSampler(spec, mu=0.6)
    out = sampler.sample(views, seed=3)
    assert [c[1].seed for c in recorder.calls] == [view_seed(3, 0), view_seed(3, 2)]
    assert view_seed(3, 0) != view_seed(3, 2)  # the views do not share their random draws
    clearance = TrialConfig().source_table_margin
    for (options, context, obj, table_O, view), i in zip(recorder.calls, (0, 2), strict=True):
        assert options == spec.options and context.mu == 0.6
        assert context.hand is sampler.hand  # one hand shared by every source
        np.testing.assert_allclose(obj.sdf.mesh.extents, [0.06, 0.06, 0.12], atol=1e-9)
        expected = table_plane_in_object(views[i].X_WOhat, views[i].table_plane)
        expected[3] -= clearance  # what trial.run gives its source
        np.testing.assert_allclose(table_O, expected)
        assert view.crop_rgbd is views[i].crop and view.crop_mask is views[i].crop_mask
        np.testing.assert_array_equal(view.X_WO, views[i].X_WOhat)
        np.testing.assert_array_equal(view.X_WC, views[i].X_WC)
    assert out.view.tolist() == [0, 2] and out.q_pregrasp.shape == (2, 7)
    for k, i in enumerate((0, 2)):  # inv(X_WO) X_WOhat X_OhatH: the true frame
        marked = np.eye(4)
        marked[:3, 3] = [0.0, 0.0, 0.2]
        np.testing.assert_allclose(
            out.X_OH[k], np.linalg.inv(views[i].X_WO) @ views[i].X_WOhat @ marked, atol=1e-12)
    assert out.timings["volume"] == pytest.approx(0.5)
    assert out.timings["sample_and_refine"] == pytest.approx(out.timings["generate"] - 0.5)
    assert out.metadata["source_metadata"] == [{"seed": view_seed(3, 0)},
                                               {"seed": view_seed(3, 2)}]
    sampler.sample(views, seed=3)  # a sampler is reused: its sources are made once per seed
    assert len(recorder.made) == 2 and len(recorder.calls) == 4


def test_sa_runs_once_on_the_first_usable_view_with_the_units_seed(recorder):
    views = fake_views()
    views[0].status = "completion: failed"
    out = ViewSampler(SourceSpec("sa", SaOptions(12))).sample(views, seed=5)
    ((options, context, _, _, view),) = recorder.calls
    assert context.seed == 5 and options.iterations == 12
    assert out.metadata["options"] == {"sa_iterations": 12}
    assert view.crop_rgbd is views[2].crop and out.view.tolist() == [2]


def test_no_usable_view_and_a_source_that_finds_nothing(recorder, monkeypatch):
    views = fake_views()
    for view in views:
        view.status = "perception: no object cluster"
    with pytest.raises(GraspDataError, match="no view of the object"):
        ViewSampler("sa").sample(views, seed=0)
    monkeypatch.setattr(Recorder, "generate", lambda self, obj, table_plane_O=None, view=None:
                        CandidateSet(False, "sa: no legal grasp"))
    out = ViewSampler("sa").sample(fake_views(), seed=0)
    assert len(out) == 0 and out.metadata["failed"] == [{"view": 0,
                                                         "status": "sa: no legal grasp"}]


def test_the_registrys_sources_run_on_views_for_real(tmp_path):
    """The real ``sa`` and ``multifingan`` (an untrained checkpoint) on the fake views."""
    from models.multifingan import MultiFinGan

    views = fake_views()
    checkpoint = MultiFinGan().save(tmp_path / "untrained.pt", {"epochs_run": 0})
    mf = ViewSampler(SourceSpec("multifingan", MultiFinGanOptions(str(checkpoint), 4))
                     ).sample(views, 1)
    assert mf.X_OH.shape == (8, 4, 4) and mf.view.tolist() == [0] * 4 + [2] * 4
    assert mf.metadata["source_metadata"][0]["checkpoint_epochs"] == 0
    sa = ViewSampler(SourceSpec("sa", SaOptions(200))).sample(views, 1)
    assert sa.metadata["source_metadata"][0]["iterations"] == 200
    assert set(sa.view.tolist()) <= {0}
