"""The typed seams: today's implementations satisfy their protocols, and a grasp source is
added by registering it (its name, options and factory; a whole new source module is in
``test_source_registry.py``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from models.shape_completion import ShapeCompleter, VoxelShapeCompleter, make_completer
from motion import TimingConfig, time_joint_path
from station.protocols import SampledTrajectory, SimulatedStationRunner, StationRunner
from station.scenario import load_scenario
from station.twin.runner import StationSimulation
from trial.errors import GraspSourceError
from trial.grasp_sources import (
    CandidateSet,
    GraspSource,
    MultiFinGanOptions,
    SaGraspSource,
    SaOptions,
    SourceContext,
    SourceOptions,
    SourceSpec,
    grasp_source_names,
    make_grasp_source,
    register_grasp_source,
)
from trial.grasp_sources import base as registry
from trial.judge import Judge, SimJudge


def test_station_simulation_is_a_station_runner_and_its_judge_a_judge():
    sim = StationSimulation(load_scenario("no_camera"))
    assert isinstance(sim, StationRunner) and isinstance(sim, SimulatedStationRunner)
    assert isinstance(SimJudge(sim, sim.plant.GetBodyByName("cylinder_r3_h15").name()), Judge)


def test_planned_trajectories_are_streamable_and_completer_is_a_shape_completer():
    q = np.array([0.0, -0.78, 0.0, -2.36, 0.0, 1.57, 0.78])
    result = time_joint_path(np.array([q, q + 0.1]), TimingConfig())
    assert result.success and isinstance(result.trajectory, SampledTrajectory)
    assert result.trajectory.checked_period == TimingConfig().sample_period
    assert isinstance(VoxelShapeCompleter.from_checkpoint(), ShapeCompleter)
    assert isinstance(make_completer("convex_hull"), ShapeCompleter)


class _Fixed:
    """A source that returns one given candidate (what a new source module would hold)."""

    name = "fixed"

    def __init__(self, options, context):
        self.hand, self.seed = context.hand, context.seed

    def generate(self, obj, table_plane_O=None, view=None) -> CandidateSet:
        return CandidateSet(True, "ok", np.eye(4)[None], np.zeros((1, 7)))


@dataclass(frozen=True)
class _NoOptions(SourceOptions):
    pass


class _Undecorated(SourceOptions):
    count: int | None = None


def test_a_registered_source_is_made_by_name(monkeypatch):
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    assert isinstance(make_grasp_source(SourceSpec("sa"), SourceContext(seed=1)), SaGraspSource)
    no_options = _NoOptions
    register_grasp_source("fixed", no_options, _Fixed)
    assert grasp_source_names() == ("fixed", "multifingan", "sa")
    source = make_grasp_source(SourceSpec("fixed"), SourceContext(seed=7))
    assert isinstance(source, GraspSource) and source.seed == 7
    assert source.generate(None).success
    register_grasp_source("fixed", no_options, _Fixed)  # the same registration again: a no-op
    with pytest.raises(GraspSourceError, match="registered twice"):
        register_grasp_source("fixed", no_options, lambda options, context: None)
    with pytest.raises(GraspSourceError, match="valid: fixed, multifingan, sa"):
        SourceSpec("graspit")
    for not_options in (SourceOptions, _Undecorated, dict):  # no frozen dataclass of its own
        with pytest.raises(GraspSourceError, match="frozen dataclass"):
            register_grasp_source("loose", not_options, _Fixed)
    assert "loose" not in grasp_source_names()
    with pytest.raises(GraspSourceError, match="takes SaOptions, not MultiFinGanOptions"):
        SourceSpec("sa", MultiFinGanOptions())


def test_a_spec_is_a_name_and_that_sources_options_hashable_and_filled_in():
    assert SourceSpec() == SourceSpec("sa") == SourceSpec("sa", SaOptions())
    assert SourceSpec("sa", SaOptions(10)) != SourceSpec("sa")
    cache = {SourceSpec("multifingan", MultiFinGanOptions("m.pt", 16)): 1}
    assert cache[SourceSpec("multifingan", MultiFinGanOptions(checkpoint="m.pt", grasps=16))]
    assert SourceSpec("sa", SaOptions(10)).key_fields() == {"source": "sa", "sa_iterations": 10}
    assert SourceSpec("multifingan").key_fields() == {"source": "multifingan"}
    assert SaOptions().record() == {"sa_iterations": 40_000}
    assert MultiFinGanOptions(grasps=7).record() == {"checkpoint": None, "grasps": 7,
                                                     "approach_cone": 60.0}
    assert SourceSpec("multifingan").per_view(110).options.grasps == 110
    assert SourceSpec("sa", SaOptions(10)).per_view(110) == SourceSpec("sa", SaOptions(10))
    assert SourceSpec("sa").warm_up().options.iterations < 100
    assert SourceSpec("multifingan").warm_up().options.grasps < 5


def test_the_scenario_friction_reaches_annealing_and_evaluation():
    source = make_grasp_source(SourceSpec("sa", SaOptions(10)), SourceContext(mu=0.7))
    assert source.config.energy.quality.mu == 0.7
    assert source.config.evaluation.quality.mu == 0.7
    from cell.barrett import PAD_FRICTION
    from planner.quality import QualityConfig

    assert QualityConfig().mu == PAD_FRICTION == load_scenario().contact.mu_grasp


def test_multifingan_source_returns_grasps_the_evaluation_accepts(tmp_path):
    import trimesh

    from models.multifingan import MultiFinGan
    from planner.evaluate import EvaluationConfig, ObjectInfo, evaluate_grasps
    from planner.sdf_grid import ObjectSdf
    from trial.grasp_sources import SourceView

    checkpoint = MultiFinGan().save(tmp_path / "m.pt")
    source = make_grasp_source(SourceSpec("multifingan", MultiFinGanOptions(str(checkpoint), 16)),
                               SourceContext(seed=2))
    info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(trimesh.creation.box((0.05, 0.05, 0.1))))
    assert not source.generate(info).success  # no view: says why
    crop = np.zeros((256, 256, 4), np.float32)
    crop[..., 3] = 0.7
    mask = np.zeros((256, 256), bool)
    mask[90:170, 110:150] = True
    X_WC = np.eye(4)
    X_WC[:3, 3] = [0.55, -0.5, 0.5]
    X_WO = np.eye(4)
    X_WO[:3, 3] = [0.55, 0.05, 0.05]
    candidates = source.generate(info, None, view=SourceView(crop, mask, X_WC, X_WO))
    assert candidates.success and candidates.X_OH.shape == (16, 4, 4)
    assert candidates.q_pregrasp.shape == (16, 7) and candidates.metadata["grasps"] == 16
    ev = evaluate_grasps(source.hand, info, candidates.X_OH, candidates.q_pregrasp,
                         EvaluationConfig(close_hand=True, workers=1))
    assert ev.epsilon.shape == (16,) and np.all(np.isfinite(ev.epsilon))
    distance = np.linalg.norm(candidates.X_OH[:, :3, 3], axis=1)
    assert np.all(distance < 0.25)  # palms around the box, in its frame
    # With the table: approach directions from above it only (the untrained generator keeps
    # its initial rotations), pre-grasps a small gap short of the refined fingers (not open),
    # and the robot asked to arrive in them first.
    from trial.grasp_sources.multifingan import PRESHAPE_OPENINGS
    table_O = np.array([0.0, 0.0, 1.0, 0.05])  # the box's bottom face on the table
    on_table = source.generate(info, table_O, view=SourceView(crop, mask, X_WC, X_WO))
    from models.multifingan import SamplingConfig
    edge = -np.cos(np.radians(SamplingConfig().approach_cone_deg))  # the cap's rim
    along_up = on_table.X_OH[:, :3, 2] @ table_O[:3]
    assert np.all(along_up <= 1e-6) and np.all(along_up <= edge + 1e-6)
    assert np.any(along_up > edge - 0.1)  # out to the rim of the cap, not only from above
    # The cap is the source's option (--approach-cone).
    narrow = make_grasp_source(SourceSpec("multifingan", MultiFinGanOptions(
        str(checkpoint), 16, approach_cone=20.0)), SourceContext(seed=2))
    tight = narrow.generate(info, table_O, view=SourceView(crop, mask, X_WC, X_WO))
    assert np.all(tight.X_OH[:, :3, 2] @ table_O[:3] <= -np.cos(np.radians(20.0)) + 1e-6)
    assert tight.metadata["approach_cone_deg"] == 20.0
    assert np.any(on_table.q_pregrasp[:, 1:4] > 0.2)
    assert on_table.preshape_openings == PRESHAPE_OPENINGS and PRESHAPE_OPENINGS[0] == 0.0
    assert on_table.close_from_pregrasp and not source.generate(info).close_from_pregrasp


def test_the_contexts_stop_reaches_the_multifingan_sampling(tmp_path):
    """The trial's stop request, given to a source through its context, ends Multi-FinGAN's
    sampling (``ModelsStopped``, which the trial turns into an abort)."""
    import trimesh
    from stop_counter import StopAfter  # tests/stop_counter.py

    from models.errors import ModelsStopped
    from models.multifingan import MultiFinGan
    from planner.evaluate import ObjectInfo
    from planner.sdf_grid import ObjectSdf
    from trial.grasp_sources import SourceView

    checkpoint = MultiFinGan().save(tmp_path / "m.pt")
    info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(trimesh.creation.box((0.05, 0.05, 0.1))))
    mask = np.zeros((256, 256), bool)
    mask[90:170, 110:150] = True
    view = SourceView(np.full((256, 256, 4), 0.7, np.float32), mask, np.eye(4), np.eye(4))
    for k in (1, 2):
        stop = StopAfter(k)
        source = make_grasp_source(SourceSpec("multifingan", MultiFinGanOptions(
            str(checkpoint), 16)), SourceContext(seed=2, should_stop=stop))
        with pytest.raises(ModelsStopped):
            source.generate(info, None, view=view)
        assert stop.reads == k


def test_ranking_closes_the_fingers_on_the_table_as_on_the_object():
    """A hand with nothing in reach closes fully; with the table across finger 3's way, the
    trial's evaluation stops that finger on the table (close-hand with the table plane), as
    the real finger would."""
    import trimesh

    from perception.plane import Plane
    from planner.evaluate import EvaluationConfig, ObjectInfo, evaluate_grasps
    from planner.hand import PlannerHand
    from planner.sdf_grid import ObjectSdf
    from trial.evaluation import evaluate_candidates

    hand = PlannerHand()
    info = ObjectInfo.from_sdf(ObjectSdf.from_mesh(trimesh.creation.box((0.04, 0.04, 0.03))))
    X_OH = np.eye(4)
    X_OH[:3, :3] = np.column_stack([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
    X_OH[:3, 3] = [0.3, 0.0, 0.0]  # far from the box: nothing in reach
    q = np.zeros((1, 7))
    config = EvaluationConfig(close_hand=True, workers=1)
    free = evaluate_grasps(hand, info, X_OH[None], q, config)
    f3 = hand.fingers[2]
    open_poses = hand.link_poses(X_OH[None], q)[0]
    closed_poses = hand.link_poses(X_OH[None], free.q)[0]
    tip = [hand.link_points(f3.distal) @ P[f3.distal, :3, :3].T + P[f3.distal, :3, 3]
           for P in (open_poses, closed_poses)]
    n = -(tip[1].mean(0) - tip[0].mean(0))
    n /= np.linalg.norm(n)
    lowest = min(float(((hand.link_points(li) @ open_poses[li, :3, :3].T
                         + open_poses[li, :3, 3]) @ n).min()) for li in (f3.proximal, f3.distal))
    table = Plane(n, 0.01 - lowest)  # 1 cm ahead of the open finger 3
    ranked = evaluate_candidates(hand, info, CandidateSet(True, "ok", X_OH[None], q),
                                 np.eye(4), table, 0.1, config=config)
    assert ranked.q_grasp[0, 3] < free.q[0, 3] - 0.05  # finger 3 stopped on the table
    blocked = evaluate_grasps(hand, info, X_OH[None], q, config, np.r_[n, table.offset])
    np.testing.assert_allclose(ranked.q_grasp, blocked.q)  # the planner's close-hand with it
