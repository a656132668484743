"""Grasp trials on the simulated station: one seeded end-to-end trial, failures that command no
motion, the command stream, the judge and the app's exits."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from cell.paths import REPO_ROOT
from motion import check_command_stream
from station.scenario import load_scenario
from station.streaming import CommandStream
from trial.errors import GraspSourceError
from trial.grasp_sources import (
    MultiFinGanOptions,
    SaOptions,
    SourceContext,
    SourceSpec,
    make_grasp_source,
)
from trial.judge import JUDGED_PHASES, SimJudge
from trial.log import TrialLog
from trial.run import TrialConfig
from trial.series import SeriesConfig, run_series

APP = REPO_ROOT / "apps" / "run_grasp_trial.py"


@pytest.fixture(scope="module")
def completer():
    from models.shape_completion import VoxelShapeCompleter
    return VoxelShapeCompleter.from_checkpoint()


def test_a_seeded_end_to_end_trial_on_a_primitive_succeeds_and_is_logged(tmp_path, completer):
    """Camera -> segmentation -> completion -> short SA -> evaluation -> plan -> execution
    -> judge -> log, on the default scenario's cylinder, one seeded trial.

    The twin and every stage are deterministic for a seed, so the verdict is exact, not a rate.
    Seed 4 is one whose outcome has margin: its top-ranked candidate (force closure, epsilon
    about 0.12) is planned and executed and holds with 7 links in contact, turning 0.8 degrees
    in the hand over the whole protocol. (Of seeds 0-7, measured 2026-12-22 with
    ``apps/run_grasp_trial.py --sa-iterations 2000 --trials 8``, all held but seed 0, whose
    rank-4 fallback closed on nothing.)"""
    seed = 4
    config = SeriesConfig("default", trials=1, seed=seed,
                          trial=TrialConfig(SourceSpec("sa", SaOptions(2000))))
    with TrialLog(tmp_path / "trials.sqlite") as log:
        outcomes = list(run_series(load_scenario("default"), config, log, completer))
    (result,) = [o.result for o in outcomes]
    assert result.success, (result.failed_stage, result.reason)
    assert result.judge.status == "held" and result.judge.failed_phase is None
    assert all(result.judge.phases[p].held for p in JUDGED_PHASES)
    assert result.judge.phases["lift"].rise > 0.1
    index = 0
    with TrialLog(tmp_path / "trials.sqlite") as log:
        rows = log.trials()
        row = rows[index]
        t, Q = log.trajectory(row.id)
        # --resume: the series is complete, nothing runs again.
        again = SeriesConfig("default", trials=1, seed=seed, resume=True,
                             trial=TrialConfig(SourceSpec("sa", SaOptions(2000))))
        assert list(run_series(load_scenario("default"), again, log, completer)) == []
    assert len(rows) == 1 and [r.series_k for r in rows] == [0] and row.seed == seed
    assert {r.series_key for r in rows} == {config.key()}
    assert row.success and row.object_name == "cylinder_r3_h15" and row.grasp_source == "sa"
    assert row.failed_stage is None and not row.oracle_perception
    assert row.extra["sa_iterations"] == 2000
    settle = row.extra["settle"]  # captured once the twin's object was at rest
    assert settle["at_rest"] and settle["time"] >= 0.5 - 1e-9 and settle["turned_deg"] < 1.0
    assert "cylinder_r3_h15" in row.extra["scenario_yaml"]  # stored for replay
    assert row.num_candidates > 0 and row.chosen_grasp is not None
    over = row.extra["plan"]["passed_over"]  # why better-ranked candidates were not executed
    assert over["rank"] == row.chosen_grasp["rank"]
    assert sum(over["by_phase"].values()) == over["rank"]
    assert row.mu == load_scenario("default").contact.mu_grasp  # one friction model, logged
    # The logged scores are those of the executed candidate (not of the best-ranked one).
    ranked, chosen = result.ranked, row.chosen_index
    assert row.epsilon == pytest.approx(float(ranked.epsilon[chosen]))
    assert row.force_closure == bool(ranked.evaluation.force_closure[chosen])
    np.testing.assert_allclose(row.chosen_grasp["q"], ranked.q_grasp[chosen])
    assert set(row.stage_times) >= {"perception", "completion", "grasp_source", "evaluation",
                                    "planning", "execution", "judge"}
    # The logged command stream is what the station received at 1 kHz: within Franka's limits,
    # from the start configuration through every phase back to it.
    assert np.allclose(np.diff(t), 1e-3)
    check = check_command_stream(t - t[0], Q)
    assert check.success, check.status
    np.testing.assert_allclose(Q[-1], Q[0], atol=1e-6)  # back at the start (measured twice)
    assert np.abs(Q - Q[0]).max() > 0.3


def test_unreachable_object_fails_in_planning_and_commands_no_motion(tmp_path):
    """Oracle perception (so the far object is 'seen'): every candidate fails IK, the arm
    command stream is the start configuration throughout."""
    scenario = load_scenario(data="""
cameras: {}
object: {name: box_5x5x5, X_WO: {translation: [1.0, 0.42, 0.025]}}""")
    config = SeriesConfig("inline", trials=1, seed=1, trial=TrialConfig(
        SourceSpec("sa", SaOptions(300)), oracle_perception=True))
    with TrialLog(tmp_path / "trials.sqlite") as log:
        (outcome,) = list(run_series(scenario, config, log))
        (row,) = log.trials()
        t, Q = log.trajectory(row.id)
    result = outcome.result
    assert not result.success and result.failed_stage == "planning"
    assert result.reason.startswith("no_reachable_grasp") or result.reason == "no_candidates"
    assert row.failed_stage == "planning" and row.oracle_perception
    assert row.extra["arm_moved"] is False
    assert np.all(Q == Q[0]) and len(t) > 1
    assert result.execution is None


class _FakeSim:
    """Time, an arm command input and a measured position (follows the command exactly)."""

    def __init__(self, q0):
        self.time, self._q, self.function = 0.0, np.asarray(q0, dtype=float), None

    def panda_q(self):
        return self.function(self.time) if self.function else self._q

    def command_arm(self, function):
        self.function = function

    def advance(self, duration):
        self.time += duration

    def object_pose(self):
        return RigidTransform([0.5, 0.0, self.height])


class _Trajectory:
    def __init__(self, Q, checked_period=1e-3):
        self.Q, self.q_end = np.asarray(Q), np.asarray(Q)[-1]
        self.checked_period = checked_period

    def sample(self, dt):
        return np.arange(len(self.Q)) * dt, self.Q


def test_command_stream_records_holds_and_segments_at_1khz():
    q0 = np.zeros(7)
    sim = _FakeSim(q0)
    stream = CommandStream(sim)
    sim.advance(0.005)  # 5 ms hold (e.g. a hand motion)
    segment = np.outer(np.linspace(0.0, 0.01, 11), np.ones(7))
    stream.play(_Trajectory(segment), settle_time=0.004)
    t, Q = stream.arrays()
    assert np.allclose(np.diff(t), 1e-3) and len(t) == 5 + 10 + 4 + 1
    np.testing.assert_array_equal(Q[:6], np.zeros((6, 7)))
    np.testing.assert_array_equal(Q[5:16], segment)
    np.testing.assert_array_equal(Q[16:], np.tile(segment[-1], (4, 1)))
    assert np.allclose(sim.panda_q(), segment[-1])


class _JudgedSim:
    """Object and palm poses and the hand links touching the object, set by the test."""

    def __init__(self):
        self.X_WO, self.X_WH = RigidTransform([0.5, 0.0, 0.05]), RigidTransform([0.5, 0.0, 0.12])
        self.touching = {"bh282::bh_finger_13_link", "bh282::bh_finger_33_link", "table::top"}

    def object_pose(self):
        return self.X_WO

    def frame_pose(self, name):
        assert name == "bh_palm"
        return self.X_WH

    def bodies_in_contact_with(self, name):
        assert name == "box"
        return self.touching


def _lift(sim, dz):
    sim.X_WO = RigidTransform(sim.X_WO.rotation(), sim.X_WO.translation() + [0, 0, dz])
    sim.X_WH = RigidTransform(sim.X_WH.rotation(), sim.X_WH.translation() + [0, 0, dz])


def test_judge_follows_every_phase_of_the_protocol():
    sim = _JudgedSim()
    judge = SimJudge(sim, "box")
    assert judge.result().status.startswith("not_judged")  # never closed
    judge.observe("close")
    _lift(sim, 0.15)
    sim.touching = sim.touching - {"table::top"}
    assert judge.observe("lift").held
    assert judge.result().status == "not_judged: return was not reached"
    for phase in ("return", "rotate_plus"):
        assert judge.observe(phase).held
    # -90 deg: the object turned 30 deg in the hand (pivoting in a pinch): slipped.
    sim.X_WO = RigidTransform(RotationMatrix.MakeZRotation(np.radians(30)) @ sim.X_WO.rotation(),
                              sim.X_WO.translation())
    verdict = judge.observe("rotate_minus")
    assert not verdict.held and verdict.status.startswith("slipped (30.0 deg")
    assert verdict.slip_rotation == pytest.approx(np.radians(30))
    assert verdict.slip_translation < 1e-9
    result = judge.result()
    assert not result.success and result.failed_phase == "rotate_minus"
    assert result.status.startswith("rotate_minus: slipped")
    assert result.to_json()["phases"]["lift"]["held"] is True


@pytest.mark.parametrize("change, message", [
    (lambda s: setattr(s, "touching", {"bh282::bh_finger_13_link"}), "1 hand links"),
    (lambda s: setattr(s, "X_WO", RigidTransform([0.5, 0.2, 0.2])), "from the palm"),
    (lambda s: _lift(s, -0.13), "rose"),
    (lambda s: setattr(s, "X_WO", RigidTransform([0.5, 0.04, 0.2])), "slipped (0.040 m"),
])
def test_judge_fails_the_first_phase_that_does_not_hold(change, message):
    sim = _JudgedSim()
    judge = SimJudge(sim, "box")
    judge.observe("close")
    _lift(sim, 0.15)
    assert judge.observe("lift").held
    change(sim)
    assert not judge.observe("return").held
    for phase in ("rotate_plus", "rotate_minus"):
        judge.observe(phase)
    result = judge.result()
    assert result.failed_phase == "return" and message in result.status, result.status


def test_grasp_sources(tmp_path):
    sa = make_grasp_source(SourceSpec("sa", SaOptions(100)), SourceContext(seed=3))
    assert sa.config.seed == 3 and sa.config.iterations == 100
    missing = SourceSpec("multifingan", MultiFinGanOptions(str(tmp_path / "missing.pt")))
    with pytest.raises(GraspSourceError, match="train_multifingan"):
        make_grasp_source(missing)
    with pytest.raises(GraspSourceError, match="train_multifingan"):
        missing.options.check()  # what the apps check before any work
    with pytest.raises(GraspSourceError, match="valid: multifingan, sa"):
        make_grasp_source("graspit")


@pytest.mark.parametrize("args, code, message", [
    (["--hardware"], 2, "in-process only"),
    (["--scenario", "no_such_scenario"], 2, "unknown scenario"),
])
def test_app_bad_input_exits_with_a_clear_message(tmp_path, args, code, message):
    """As a process (the table of bad inputs in tests/test_bad_inputs.py runs in-process)."""
    run = subprocess.run([sys.executable, str(APP), "--log", str(tmp_path / "t.sqlite"), *args],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == code, run.stderr
    assert message in run.stderr


def test_replay_rebuilds_the_scenario_and_records_the_arm():
    from pydrake.common.yaml import yaml_dump_typed

    from cell.panda import PANDA_READY_Q
    from station.scenario import Scenario
    from trial.errors import ReplayError
    from trial.replay import replay_html

    t = np.arange(0.0, 0.5, 1e-3)
    Q = np.tile(PANDA_READY_Q, (len(t), 1))
    Q[:, 0] += 0.4 * t
    html = replay_html(yaml_dump_typed(Scenario()), t, Q, fps=20)
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:2000].lower()
    assert "set_animation" in html and len(html) > 100_000  # an animation with the geometry
    with pytest.raises(ReplayError, match="no stored scenario"):
        replay_html("", t, Q)


def test_a_stage_that_raises_ends_the_trial_as_an_error(tmp_path):
    """'The computation failed' is a logged failure of its stage, distinct from 'no grasp'."""

    class _Broken:
        hand = None

        def generate(self, obj, table_plane_O=None, view=None):
            raise RuntimeError("solver crashed")

    scenario = load_scenario("no_camera")
    config = SeriesConfig("no_camera", trials=1, trial=TrialConfig(oracle_perception=True))
    with TrialLog(tmp_path / "trials.sqlite") as log:
        (outcome,) = list(run_series(scenario, config, log, source=_Broken()))
        (row,) = log.trials()
    assert not outcome.result.success
    assert row.failed_stage == "grasp_source"
    assert row.reason == "error: RuntimeError: solver crashed" and row.extra["error"] is True


def test_app_refuses_an_own_mesh_that_is_not_watertight(tmp_path):
    import trimesh

    mesh = trimesh.creation.box((0.05, 0.05, 0.1))
    mesh.faces = mesh.faces[:-2]
    mesh.export(tmp_path / "open_box.obj")
    run = subprocess.run([sys.executable, str(APP), "--log", str(tmp_path / "t.sqlite"),
                          "--object", str(tmp_path / "open_box.obj")],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 2, run.stderr
    assert "not watertight" in run.stderr and "--repair" in run.stderr


def test_multifingan_source_runs_a_trial_end_to_end(tmp_path, completer):
    """The multifingan source in the twin: the trial's crop and completed mesh -> sampled,
    refined grasps -> the same evaluation, planning, execution and log as SA. An untrained
    network (weights from its seed) is enough to exercise the path; its success is not
    asserted, only that the trial passed the grasp source with the sampled grasps."""
    from models.multifingan import MultiFinGan
    checkpoint = MultiFinGan().save(tmp_path / "untrained.pt", {"epochs_run": 0})
    config = SeriesConfig("default", trials=1, seed=0, trial=TrialConfig(
        SourceSpec("multifingan", MultiFinGanOptions(str(checkpoint), 60))))
    with TrialLog(tmp_path / "trials.sqlite") as log:
        (outcome,) = list(run_series(load_scenario("default"), config, log, completer))
    result = outcome.result
    assert result.failed_stage not in ("perception", "completion", "grasp_source"), \
        (result.failed_stage, result.reason)
    with TrialLog(tmp_path / "trials.sqlite") as log:
        (row,) = log.trials()
    assert row.grasp_source == "multifingan" and row.num_candidates == 60
    assert "grasp_source" in row.stage_times
    # The record carries this source's settings, not SA's.
    assert "sa_iterations" not in row.extra
    assert row.extra["checkpoint"] == str(checkpoint) and row.extra["grasps"] == 60
    if row.chosen_grasp is not None:  # the robot closes from the source's pre-grasp posture
        from motion.model import preshape
        from trial.grasp_sources.multifingan import PRESHAPE_OPENINGS
        chosen = row.chosen_grasp
        assert any(np.allclose(chosen["q_preshape"], preshape(chosen["q_pregrasp"], o))
                   for o in PRESHAPE_OPENINGS)
        np.testing.assert_allclose(chosen["q_arrival"], chosen["q_pregrasp"], atol=1e-12)
        phases = list(row.extra["execution"]["phases"])
        if "close" in phases:  # the fingers went to the pre-grasp at the grasp pose first
            assert phases.index("arrive") == phases.index("close") - 1


def test_hardware_judges_from_the_hand_and_from_the_operator():
    from types import SimpleNamespace

    from trial.judge import HandJudge, OperatorJudge

    class _Hand:
        grasp_q = (0.3, 1.0, 1.0, 1.0, 0.3, 0.3, 0.3)

        def hand_state(self):
            return SimpleNamespace(grasp_q=self.grasp_q)

    runner = _Hand()
    judge = HandJudge(runner)
    judge.expect([0.3, 1.0, 1.05, 0.95, 0.3, 0.3, 0.3])
    for phase in ("close", "lift", "return"):
        assert judge.observe(phase).held
    runner.grasp_q = (0.3, 1.6, 1.7, 1.0, 0.5, 0.5, 0.3)  # two fingers closed past it
    verdict = judge.observe("rotate_plus")
    assert not verdict.held and "2 fingers closed past the object" in verdict.status
    result = judge.result()
    assert not result.success and result.failed_phase == "rotate_plus"
    answers = iter(["maybe", "y", "y", "y", "Y", "n"])
    operator = OperatorJudge(ask=lambda question: next(answers))
    for phase in ("close", "lift", "return", "rotate_plus", "rotate_minus"):
        operator.observe(phase)
    result = operator.result()
    assert result.failed_phase == "rotate_minus" and "the operator" in result.status


def test_the_record_says_why_better_ranked_candidates_were_passed_over():
    from types import SimpleNamespace

    from trial.evaluation import passed_over, passed_over_text

    # Six candidates: 0 and 4 have force closure, 4 reaches below the table (left out).
    evaluation = SimpleNamespace(force_closure=np.array([True, False, False, False, True,
                                                         False]))
    ranked = SimpleNamespace(order=np.array([0, 2, 1, 3, 5]), evaluation=evaluation)
    attempts = [{"index": 0, "opening": None, "phase": "pregrasp", "reason": "no IK"},
                {"index": 2, "opening": 0.1, "phase": "approach", "reason": "collision"},
                {"index": 2, "opening": 0.3, "phase": "pregrasp", "reason": "no IK"}]
    summary = passed_over(ranked, 1, attempts)  # executed: candidate 1, rank 2 (0-based)
    assert summary == {"rank": 2, "by_phase": {"pregrasp": 2}, "force_closure_above": 1,
                       "force_closure_below_table": 1}
    assert passed_over_text(summary) == (
        "executed rank 3: ranks 1-2 (1 with force closure) failed planning at pregrasp 2; "
        "1 force-closure candidates reach below the table")
    first = passed_over(ranked, 0, [])
    assert first["rank"] == 0 and passed_over_text(first).startswith("executed rank 1")
    assert passed_over(ranked, 3, attempts[:1])["by_phase"] == {"pregrasp": 1, "not tried": 2}
