"""Inverse kinematics of the hand frame ``bh_palm`` with Drake's ``InverseKinematics``: position
and orientation constraints, joint limits, a minimum distance to everything the hand and arm
may not touch (hand-object pairs excluded at the grasp), a cost to stay near a seed; random
restarts; every solution is re-checked by the planning model's collision checker.

``solve_cartesian_line`` follows a straight line of the hand (approach, lift) by IK waypoints.

A ``should_stop`` callable (a Ctrl-C of the trial) is read between restarts and waypoints and
inside each solve, at every evaluation of the program (a visualization callback: one solve of a
pose the arm cannot reach with its collision constraint took up to 2.6 s here); when it returns
True the solve is ended and the result is ``stopped``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from cell.barrett import HAND_FRAME
from motion.errors import MotionInputError
from motion.model import ArmCollisionChecker, PlanningModel

__all__ = ["CartesianResult", "IkConfig", "IkResult", "hand_pose_reachable", "solve_cartesian_line",
           "solve_hand_ik"]

LOGGER = logging.getLogger(__name__)
IK_STATUSES = ("ok", "no_solution", "in_collision", "solver_error", "stopped")


@dataclass(frozen=True)
class IkConfig:
    position_tolerance: float = 1e-3
    """[m] largest distance of the hand frame origin from its target (a box of half-width
    tolerance / sqrt(3) per axis)."""
    orientation_tolerance: float = 0.01
    """[rad] of the hand frame orientation."""
    min_distance: float = 0.003
    """[m] least signed distance between collision geometries (IK constraint); the checker's
    paddings (1 cm to the environment, 3 mm hand-table) are applied when the solution is
    checked."""
    influence_distance: float = 0.05
    """[m] distance beyond which pairs do not enter the minimum-distance constraint."""
    restarts: int = 3
    """Random initial guesses tried after the seed [-]."""
    restart_spread: float = 0.6
    """[rad] half-width of the uniform perturbation of the seed for a restart."""
    seed: int = 0
    """Of the restarts' random generator."""
    line_step: float = 0.01
    """[m] between waypoints of a Cartesian line."""
    max_joint_step: float = 0.15
    """[rad] largest change of any joint between consecutive line waypoints (larger: the IK
    jumped to another branch, the line fails)."""


@dataclass
class IkResult:
    success: bool
    status: str
    """One of IK_STATUSES."""
    q: np.ndarray | None
    """(7,) [rad] arm positions."""
    attempts: int
    wall_time: float
    """[s]."""
    detail: str = ""
    """For ``in_collision``: the colliding body pairs of the last solution found."""


@dataclass
class CartesianResult:
    success: bool
    status: str
    """``ok`` or ``ik_failed at k/n`` / ``joint_jump at k/n`` / ``edge_in_collision at k/n`` /
    ``stopped at k/n`` (its ``should_stop``)."""
    waypoints: np.ndarray | None
    """(k, 7) [rad], first = the given start."""
    wall_time: float


def _check_pose(X_WH) -> RigidTransform:
    if not isinstance(X_WH, RigidTransform):
        X = np.asarray(X_WH, dtype=float)
        if X.shape != (4, 4) or not np.all(np.isfinite(X)):
            raise MotionInputError(f"hand pose must be a RigidTransform or a finite 4x4, got "
                                   f"{X.shape}")
        X_WH = RigidTransform(X)
    return X_WH


def _program(model: PlanningModel, X_WH: RigidTransform, q_hand8, q_nominal,
             hand_object_allowed: bool, config: IkConfig, collisions: bool = True):
    plant = model.plant
    context = model.diagram.CreateDefaultContext()
    if hand_object_allowed:
        model.filter_hand_object_in_context(context)
    plant_context = plant.GetMyMutableContextFromRoot(context)
    ik = InverseKinematics(plant, plant_context, with_joint_limits=True)
    q, prog = ik.q(), ik.get_mutable_prog()
    hand = model.hand_index
    prog.AddBoundingBoxConstraint(q_hand8, q_hand8, q[hand])
    prog.AddBoundingBoxConstraint(model.q_min, model.q_max, q[model.arm_index])
    frame = plant.GetFrameByName(HAND_FRAME)
    tol = config.position_tolerance / np.sqrt(3.0)
    p = X_WH.translation()
    ik.AddPositionConstraint(frame, np.zeros(3), plant.world_frame(), p - tol, p + tol)
    ik.AddOrientationConstraint(plant.world_frame(), X_WH.rotation(), frame, RotationMatrix(),
                                config.orientation_tolerance)
    if collisions:
        ik.AddMinimumDistanceLowerBoundConstraint(config.min_distance,
                                                  config.influence_distance)
    arm = model.arm_index
    prog.AddQuadraticErrorCost(np.eye(7), q_nominal, q[arm])
    return prog, q


class _SolveStopped(Exception):
    """Raised by the stop's callback to end a solve (the solver reports it as an error)."""


class _StopWatch:
    """``should_stop`` read at every evaluation of ``prog`` (a visualization callback, which
    ends the solve by raising) and between solves (``stopped``)."""

    def __init__(self, prog, variables, should_stop: Callable[[], bool] | None) -> None:
        self.should_stop, self.stopped = should_stop, False
        if should_stop is not None:
            prog.AddVisualizationCallback(self._callback, variables)

    def _callback(self, _x) -> None:
        if self.should_stop():
            self.stopped = True
            raise _SolveStopped

    def now(self) -> bool:
        """Read ``should_stop`` between solves."""
        self.stopped = self.stopped or (self.should_stop is not None and self.should_stop())
        return self.stopped


def solve_hand_ik(model: PlanningModel, X_WH, q_seed, q_hand8, hand_object_allowed=False,
                  config: IkConfig = IkConfig(), q_nominal=None, checker=None,
                  should_stop: Callable[[], bool] | None = None) -> IkResult:
    """Arm positions [rad] putting ``bh_palm`` at ``X_WH`` with the hand at ``q_hand8``.

    ``hand_object_allowed`` leaves hand-object pairs out of the minimum-distance constraint.
    Tries ``q_seed`` first, then ``config.restarts`` perturbed seeds; a solution counts only if
    ``checker`` (default: the model's checker with the same hand-object rule) finds it free.
    ``q_nominal`` (default ``q_seed``) is what the cost pulls towards. ``should_stop`` (None:
    never; module docstring): when it returns True the result is ``stopped``.
    """
    start = time.perf_counter()
    X_WH = _check_pose(X_WH)
    q_seed = np.asarray(q_seed, dtype=float)
    if q_seed.shape != (7,) or not np.all(np.isfinite(q_seed)):
        raise MotionInputError(f"q_seed must be 7 finite arm positions [rad], got {q_seed}")
    q_nominal = q_seed if q_nominal is None else np.asarray(q_nominal, dtype=float)
    q_hand8 = np.asarray(q_hand8, dtype=float)
    checker = checker or ArmCollisionChecker(model, q_hand8, hand_object_allowed)
    prog, q = _program(model, X_WH, q_hand8, q_nominal, hand_object_allowed, config)
    watch = _StopWatch(prog, prog.decision_variables(), should_stop)
    rng = np.random.default_rng(config.seed)
    status = "no_solution"
    for attempt in range(1 + config.restarts):
        guess = q_seed if attempt == 0 else np.clip(
            q_seed + rng.uniform(-config.restart_spread, config.restart_spread, 7),
            model.q_min, model.q_max)
        if watch.now():
            return IkResult(False, "stopped", None, attempt, time.perf_counter() - start)
        try:
            result = Solve(prog, model.full_q(guess, q_hand8))
        except RuntimeError as error:  # FCL's distance query can fail on touching capsules
            if watch.stopped:  # the stop's callback ended the solve
                return IkResult(False, "stopped", None, attempt + 1,
                                time.perf_counter() - start)
            LOGGER.warning("IK attempt %d: the solver stopped on an error (%s); next guess",
                           attempt + 1, str(error).splitlines()[0][:200])
            status = "solver_error" if status == "no_solution" else status
            continue
        if not result.is_success():
            continue
        q_arm = result.GetSolution(q)[model.arm_index]
        if checker.config_free(q_arm):
            return IkResult(True, "ok", q_arm, attempt + 1, time.perf_counter() - start)
        status, colliding = "in_collision", q_arm
        if hand_pose_collides(model, checker, q_arm):
            break  # the hand's pose alone collides: no other arm configuration can help
    detail = ""
    if status == "in_collision":
        detail = ", ".join(f"{a}-{b}" for a, b in checker.colliding_pairs(colliding)[:4])
    return IkResult(False, status, None, attempt + 1, time.perf_counter() - start, detail)


def hand_pose_collides(model: PlanningModel, checker: ArmCollisionChecker, q_arm) -> bool:
    """Whether every colliding pair at ``q_arm`` is a hand link against the scene (object,
    table, board): those depend on the hand's pose and posture only, which IK holds fixed."""
    pairs = checker.colliding_pairs(q_arm)
    hand, robot = model.hand_rigid_body_names, model.robot_body_names
    return bool(pairs) and all((a in hand and b not in robot) or (b in hand and a not in robot)
                               for a, b in pairs)


def hand_pose_reachable(model: PlanningModel, X_WH, q_seed, q_hand8,
                        config: IkConfig = IkConfig()) -> IkResult:
    """IK of the hand pose by kinematics alone (joint limits, no collision constraint nor
    check), from ``q_seed`` and ``config.restarts`` perturbed seeds: a cheap relaxation of
    :func:`solve_hand_ik` that screens out poses the arm cannot reach at all, and whose
    solution seeds the full IK. ``status`` is ``ok`` or ``no_solution``."""
    start = time.perf_counter()
    X_WH = _check_pose(X_WH)
    q_seed = np.asarray(q_seed, dtype=float)
    q_hand8 = np.asarray(q_hand8, dtype=float)
    prog, q = _program(model, X_WH, q_hand8, q_seed, False, config, collisions=False)
    rng = np.random.default_rng(config.seed)
    for attempt in range(1 + config.restarts):
        guess = q_seed if attempt == 0 else np.clip(
            q_seed + rng.uniform(-config.restart_spread, config.restart_spread, 7),
            model.q_min, model.q_max)
        result = Solve(prog, model.full_q(guess, q_hand8))
        if result.is_success():
            return IkResult(True, "ok", result.GetSolution(q)[model.arm_index], attempt + 1,
                            time.perf_counter() - start)
    return IkResult(False, "no_solution", None, 1 + config.restarts,
                    time.perf_counter() - start)


def solve_cartesian_line(model: PlanningModel, q_start, X_WH_end, q_hand8,
                         hand_object_allowed=False, config: IkConfig = IkConfig(),
                         check_hand_object: bool | None = None,
                         hand_object_touch: bool = False,
                         should_stop: Callable[[], bool] | None = None) -> CartesianResult:
    """Waypoints moving the hand on the straight line from its pose at ``q_start`` to
    ``X_WH_end`` (orientation interpolated), every ``config.line_step``; each consecutive pair
    must be a collision-free joint-space edge and differ by at most ``max_joint_step``.

    ``hand_object_allowed``: hand-object pairs left out of IK's distance constraint;
    ``check_hand_object`` (default: ``not hand_object_allowed``): whether the collision check
    of the waypoints and edges includes them; ``hand_object_touch``: checked with the padding of
    a hand meant to touch the object (a line that ends at the grasp), else with the clearance
    of a free motion (``PlanningModelConfig``). ``should_stop``: read by each waypoint's IK
    (``solve_hand_ik``); a stop fails the line with ``stopped at k/n``."""
    start = time.perf_counter()
    X_WH_end = _check_pose(X_WH_end)
    q_start = np.asarray(q_start, dtype=float)
    X_WH_start = model.hand_pose(q_start, q_hand8)
    p0, p1 = X_WH_start.translation(), X_WH_end.translation()
    n = max(1, int(np.ceil(np.linalg.norm(p1 - p0) / config.line_step)))
    q0 = X_WH_start.rotation().ToQuaternion()
    q1 = X_WH_end.rotation().ToQuaternion()
    if check_hand_object is None:
        check_hand_object = not hand_object_allowed
    checker = ArmCollisionChecker(model, q_hand8, hand_object_allowed=not check_hand_object,
                                  hand_object_touch=hand_object_touch)
    waypoints = [q_start]
    line_config = IkConfig(**{**config.__dict__, "restarts": 0})
    for k in range(1, n + 1):
        s = k / n
        target = RigidTransform(_slerp(q0, q1, s), (1 - s) * p0 + s * p1)
        ik = solve_hand_ik(model, target, waypoints[-1], q_hand8, hand_object_allowed,
                           line_config, checker=checker, should_stop=should_stop)
        if ik.status == "stopped":
            return CartesianResult(False, f"stopped at {k}/{n}", None,
                                   time.perf_counter() - start)
        if not ik.success:
            return CartesianResult(False, f"ik_failed at {k}/{n} ({ik.status})", None,
                                   time.perf_counter() - start)
        if np.abs(ik.q - waypoints[-1]).max() > config.max_joint_step:
            return CartesianResult(False, f"joint_jump at {k}/{n}", None,
                                   time.perf_counter() - start)
        if not checker.edge_free(waypoints[-1], ik.q):
            return CartesianResult(False, f"edge_in_collision at {k}/{n}", None,
                                   time.perf_counter() - start)
        waypoints.append(ik.q)
    return CartesianResult(True, "ok", np.array(waypoints), time.perf_counter() - start)


def _slerp(q0, q1, s: float) -> RotationMatrix:
    from pydrake.common.eigen_geometry import Quaternion

    a, b = q0.wxyz(), q1.wxyz()
    if np.dot(a, b) < 0.0:
        b = -b
    theta = np.arccos(np.clip(np.dot(a, b), -1.0, 1.0))
    if theta < 1e-9:
        c = a
    else:
        c = (np.sin((1 - s) * theta) * a + np.sin(s * theta) * b) / np.sin(theta)
    return RotationMatrix(Quaternion(c / np.linalg.norm(c)))
