"""Joint-space path planning (``motion.path_planner``) on toy and Drake checkers."""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np
import pytest

from motion.errors import MotionError, MotionInputError
from motion.path_planner import PathPlannerConfig, plan_joint_path

N = 7
DENSE_STEP = 0.002  # [rad] of the tests' own edge verification


class ToyChecker:
    """Box [-2, 2]^7 with obstacles in joint space [rad]: 7-D balls, a wall of discs in the
    (q0, q1) plane (all other joints free), an optional spherical shell; edges checked at
    ``step``."""

    def __init__(self, balls=(), wall=True, shell=None, step: float = 0.01):
        self.q_min, self.q_max = -2.0 * np.ones(N), 2.0 * np.ones(N)
        self.balls = [(np.asarray(c, dtype=float), r) for c, r in balls]
        # q0 = 0, q1 in [-2.3, 1.3]: the detour goes through q1 > 1.3.
        self.wall = [(np.array([0.0, y]), 0.3) for y in np.linspace(-2.0, 1.0, 11)] if wall else []
        self.shell = shell  # (center, r_in, r_out)
        self.step = step
        self.edge_calls = 0

    def config_free(self, q) -> bool:
        q = np.asarray(q, dtype=float)
        if any(np.linalg.norm(q - c) <= r for c, r in self.balls):
            return False
        if any(np.linalg.norm(q[:2] - c) <= r for c, r in self.wall):
            return False
        if self.shell is not None:
            c, r_in, r_out = self.shell
            if r_in <= np.linalg.norm(q - c) <= r_out:
                return False
        return True

    def configs_free(self, Q) -> np.ndarray:  # noqa: N803
        return np.array([self.config_free(q) for q in Q], dtype=bool)

    def edge_free(self, qa, qb, step: float | None = None) -> bool:
        self.edge_calls += step is None
        qa, qb = np.asarray(qa, dtype=float), np.asarray(qb, dtype=float)
        k = int(np.ceil(np.linalg.norm(qb - qa) / (step or self.step))) + 1
        return all(self.config_free(qa + t * (qb - qa)) for t in np.linspace(0.0, 1.0, k))


def _q(*head: float) -> np.ndarray:
    q = np.zeros(N)
    q[:len(head)] = head
    return q


START, GOAL = _q(-1.0, 0.0, 0.3), _q(1.0, 0.0, -0.3)
FAST = PathPlannerConfig(timeout=30.0, simplify_timeout=30.0, attempts=1)
"""One attempt. The wall-clock limits are wide, so that a loaded machine changes no result: OMPL
returns at its first solution and shortcutting stops once a round changes nothing, so they end
as soon as on an idle machine (a 2 s limit gave no_path, and a 1 s shortcut limit could end a
seeded path early, on a busy 2-core machine). The limits themselves are tested below."""


def _assert_valid(checker: ToyChecker, result, qs, qg) -> None:
    assert result.success and result.status == "ok"
    W = result.waypoints  # noqa: N806
    assert W.ndim == 2 and W.shape[1] == N and len(W) >= 2
    np.testing.assert_array_equal(W[0], qs)
    np.testing.assert_array_equal(W[-1], qg)
    assert np.all(W >= checker.q_min) and np.all(W <= checker.q_max)
    for a, b in zip(W[:-1], W[1:], strict=True):
        assert checker.edge_free(a, b, step=DENSE_STEP)


def test_detour_around_wall_is_collision_free():
    checker = ToyChecker(balls=[(_q(0.0, 1.7, 0.9), 0.25)])
    assert not checker.edge_free(START, GOAL, step=DENSE_STEP)
    # Its budget is not the point here: at 2 s this detour ran out of time on a loaded 2-core
    # CI machine (no_path after 2.01 s; 2.04 s to success on another run).
    result = plan_joint_path(checker, START, GOAL, FAST)
    _assert_valid(checker, result, START, GOAL)
    assert len(result.waypoints) >= 3
    assert np.max(result.waypoints[:, 1]) > 1.3  # went around the wall's end
    assert result.raw_waypoints >= len(result.waypoints)
    assert result.num_edges_checked == checker.edge_calls > 0
    assert result.planning_time > 0.0  # reported (its size is a benchmark's, not a test's)


@pytest.mark.parametrize("motion_check", ["checker", "discrete"])
def test_same_seed_same_path(motion_check):
    checker = ToyChecker()
    config = replace(FAST, motion_check=motion_check, seed=3)
    first = plan_joint_path(checker, START, GOAL, config)
    second = plan_joint_path(checker, START, GOAL, config)
    _assert_valid(checker, first, START, GOAL)
    np.testing.assert_array_equal(first.waypoints, second.waypoints)
    other = plan_joint_path(checker, START, GOAL, replace(config, seed=4))
    _assert_valid(checker, other, START, GOAL)
    assert other.waypoints.shape != first.waypoints.shape or not np.array_equal(
        other.waypoints, first.waypoints)


def test_no_simplify_keeps_raw_path():
    checker = ToyChecker()
    result = plan_joint_path(checker, START, GOAL, PathPlannerConfig(simplify=False, attempts=1))
    _assert_valid(checker, result, START, GOAL)
    assert len(result.waypoints) == result.raw_waypoints


def test_direct_edge_used_when_free():
    checker = ToyChecker()
    qs, qg = _q(-1.5, -1.0, 0.5), _q(-0.5, 1.0, -0.5, 1.0)
    result = plan_joint_path(checker, qs, qg, FAST)
    _assert_valid(checker, result, qs, qg)
    np.testing.assert_array_equal(result.waypoints, np.vstack([qs, qg]))
    assert result.raw_waypoints == 2 and result.num_edges_checked == 1


@pytest.mark.parametrize(("qs", "qg", "status"), [
    (_q(0.0, 0.0), GOAL, "start_in_collision"),
    (START, _q(0.0, -1.0), "goal_in_collision"),
    (_q(-1.0, 0.0, 2.5), GOAL, "start_out_of_limits"),
    (START, _q(1.0, 0.0, 0.0, -2.01), "goal_out_of_limits"),
])
def test_invalid_endpoints_give_typed_status(qs, qg, status):
    result = plan_joint_path(ToyChecker(), qs, qg, FAST)
    assert not result.success and result.status == status
    assert result.waypoints is None and result.num_edges_checked == 0


def test_enclosed_goal_is_no_path_within_timeout():
    checker = ToyChecker(wall=False, shell=(GOAL, 0.3, 0.45))
    config = PathPlannerConfig(timeout=0.4, attempts=2)
    result = plan_joint_path(checker, START, GOAL, config)
    assert not result.success and result.status == "no_path" and result.waypoints is None
    assert config.attempts * config.timeout <= result.planning_time
    assert result.planning_time < config.attempts * config.timeout + 1.0


def test_a_stop_ends_the_search_inside_an_attempt():
    """No path exists and the limits are long: the caller's should_stop, read by OMPL's
    termination condition, ends the search (here at its 50th reading)."""
    checker = ToyChecker(wall=False, shell=(GOAL, 0.3, 0.45))
    reads = []

    def should_stop() -> bool:
        reads.append(1)
        return len(reads) >= 50

    config = PathPlannerConfig(timeout=60.0, attempts=3)
    result = plan_joint_path(checker, START, GOAL, config, should_stop)
    assert not result.success and result.status == "stopped" and result.waypoints is None
    assert 50 <= len(reads) <= 52  # one attempt's condition, then the checks around it


def test_coarse_ompl_checks_never_return_unvalidated_edges():
    """A 0.04 rad thin wall (over all q1) separates start and goal; OMPL's discrete motion checks
    at 0.5 rad miss it: validation rejects the paths (repair re-plans as blindly, fails too)."""
    thin = ToyChecker(wall=False)
    thin.wall = [(np.array([0.0, y]), 0.02) for y in np.linspace(-2.0, 2.0, 201)]
    for repair_timeout in (0.0, 0.2):
        config = PathPlannerConfig(motion_check="discrete", validity_resolution=0.5, attempts=2,
                                   timeout=1.0, repair_timeout=repair_timeout)
        result = plan_joint_path(thin, START, GOAL, config)
        assert not result.success and result.status == "invalid_path"
        assert result.waypoints is None and result.num_edges_checked > 1


@pytest.mark.parametrize("bad", [np.full(N, np.nan), np.zeros(6), np.zeros((1, N)), "a"])
def test_malformed_configuration_raises(bad):
    with pytest.raises(MotionInputError) as info:
        plan_joint_path(ToyChecker(), bad, GOAL, FAST)
    assert isinstance(info.value, MotionError) and isinstance(info.value, ValueError)


@pytest.mark.parametrize("kwargs", [{"planner": "prm"}, {"timeout": 0.0}, {"range": np.nan},
                                    {"attempts": 0}, {"motion_check": "x"}, {"seed": -1}])
def test_bad_config_raises(kwargs):
    with pytest.raises(MotionInputError):
        PathPlannerConfig(**kwargs)


def test_checker_exception_propagates_out_of_ompl():
    class Broken(ToyChecker):
        def config_free(self, q) -> bool:
            if abs(q[0]) < 0.9 and self.edge_calls > 1:
                raise RuntimeError("checker broke")
            return super().config_free(q)

    with pytest.raises(RuntimeError, match="checker broke"):
        plan_joint_path(Broken(), START, GOAL, PathPlannerConfig(timeout=30.0))


def test_ompl_messages_go_to_logging(capfd, caplog):
    with caplog.at_level(logging.DEBUG, logger="motion.path_planner"):
        assert plan_joint_path(ToyChecker(), START, GOAL, FAST).success
    out, err = capfd.readouterr()
    assert "RRTConnect" not in out + err and "Info:" not in out + err
    assert any("RRTConnect" in r.getMessage() for r in caplog.records
               if r.name == "motion.path_planner.ompl")


# Drake ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def drake_checker():
    """Panda + BH8-282 on the table, a 0.08 x 0.08 x 0.8 m pillar at (0.5, 0, 0.4) m."""
    from pydrake.geometry import Box, ProximityProperties
    from pydrake.math import RigidTransform
    from pydrake.multibody.tree import SpatialInertia
    from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker

    from cell.panda import PANDA_Q_MAX, PANDA_Q_MIN
    from cell.paths import load_directives
    from station.ports import PANDA_JOINTS

    builder = RobotDiagramBuilder(time_step=0.001)  # discrete: the hand's drake:mimic couplers
    plant = builder.plant()
    load_directives(builder.parser(), ("panda_bh282_table.dmd.yaml",))
    pillar = plant.AddRigidBody("pillar", plant.AddModelInstance("obstacle"),
                                SpatialInertia.SolidBoxWithMass(1.0, 0.08, 0.08, 0.8))
    plant.RegisterCollisionGeometry(pillar, RigidTransform(), Box(0.08, 0.08, 0.8), "pillar",
                                    ProximityProperties())
    plant.WeldFrames(plant.world_frame(), pillar.body_frame(), RigidTransform([0.5, 0.0, 0.4]))
    plant.Finalize()
    diagram = builder.Build()
    panda = plant.GetModelInstanceByName("panda")
    robots = [panda] + [plant.GetModelInstanceByName(n) for n in ("bh282", "adapter")]
    checker = SceneGraphCollisionChecker(
        model=diagram, robot_model_instances=robots, edge_step_size=0.05,
        env_collision_padding=0.01, self_collision_padding=0.0)
    for body in plant.GetBodyIndices(plant.GetModelInstanceByName("table")):
        for name in ("panda_link0", "panda_link1"):  # link 1's capsule dips into the table
            checker.SetCollisionFilteredBetween(plant.GetBodyByName(name, panda),
                                                plant.get_body(body), True)
    index = np.array([plant.GetJointByName(n, panda).position_start() for n in PANDA_JOINTS])
    q_full = plant.GetPositions(plant.CreateDefaultContext())
    q_full[:] = 0.0  # hand joints held at 0

    class Adapter:
        q_min, q_max = np.array(PANDA_Q_MIN), np.array(PANDA_Q_MAX)

        def _full(self, q):
            full = q_full.copy()
            full[index] = q
            return full

        def config_free(self, q) -> bool:
            return bool(checker.CheckConfigCollisionFree(self._full(q)))

        def configs_free(self, Q) -> np.ndarray:  # noqa: N803
            return np.array(checker.CheckConfigsCollisionFree([self._full(q) for q in Q]))

        def edge_free(self, qa, qb) -> bool:
            return bool(checker.CheckEdgeCollisionFree(self._full(qa), self._full(qb)))

    return Adapter()


def test_drake_panda_around_pillar(drake_checker):
    mirror = np.array([-1.0, 1, 1, 1, 1, 1, 1])
    for q_start in (np.array([-0.8, 0.3, 0.0, -2.0, 0.0, 2.3, 0.785]),
                    np.array([-0.7, 0.5, 0.0, -1.8, 0.0, 2.3, 0.785])):
        q_goal = q_start * mirror
        assert drake_checker.config_free(q_start) and drake_checker.config_free(q_goal)
        assert not drake_checker.edge_free(q_start, q_goal)
        result = plan_joint_path(drake_checker, q_start, q_goal,
                                 PathPlannerConfig(timeout=30.0, simplify_timeout=30.0))
        assert result.success, result.status
        W = result.waypoints  # noqa: N806
        np.testing.assert_array_equal(W[[0, -1]], [q_start, q_goal])
        assert np.all(drake_checker.configs_free(W))
        assert all(drake_checker.edge_free(a, b) for a, b in zip(W[:-1], W[1:], strict=True))
