"""Collision-free joint-space paths for the Panda: OMPL RRT-Connect, shortcutting, validation.

:func:`plan_joint_path` first tries the straight edge start -> goal; otherwise it runs OMPL
(``RealVectorStateSpace`` over the joint limits, validity through ``checker.config_free``,
motions through ``checker.edge_free`` or OMPL's discrete validator), shortcuts the path with
``og.PathSimplifier`` and validates every edge with ``checker.edge_free`` (re-planning a failing
edge once). A returned path is always validated edge by edge.

OMPL's random numbers are seeded (``ompl.util.RNG.setSeed``) before every attempt, so equal
inputs give equal paths (unless an attempt ends at its timeout). OMPL's messages are routed to
the logger ``motion.path_planner.ompl``. Not thread-safe: OMPL's seed and log output
are process-global.
"""

from __future__ import annotations

import logging
import os
import tempfile
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from motion.errors import MotionInputError

__all__ = ["STOPPED", "ArmChecker", "PathPlannerConfig", "PathResult", "plan_joint_path"]

LOGGER = logging.getLogger(__name__)
STOPPED = "stopped"
"""Status of a search ended by its ``should_stop``."""
OMPL_LOGGER = logging.getLogger(__name__ + ".ompl")
_PLANNERS = {"rrt_connect": og.RRTConnect, "rrt": og.RRT}
_MOTION_CHECKS = ("checker", "discrete")
_OMPL_LEVELS = {"Debug:": logging.DEBUG, "Info:": logging.DEBUG, "Warning:": logging.WARNING,
                "Error:": logging.ERROR}
_RESEED_MESSAGE = "Random number generation already started"


class ArmChecker(Protocol):
    """Collision checking of the arm in joint space [rad]; ``q_min``/``q_max`` (n,) limits."""

    q_min: np.ndarray
    q_max: np.ndarray

    def config_free(self, q: np.ndarray) -> bool: ...

    def configs_free(self, Q: np.ndarray) -> np.ndarray: ...  # noqa: N803

    def edge_free(self, qa: np.ndarray, qb: np.ndarray) -> bool: ...


@dataclass(frozen=True)
class PathPlannerConfig:
    planner: str = "rrt_connect"
    """OMPL planner: 'rrt_connect' or 'rrt'."""
    timeout: float = 5.0
    """[s] wall-clock limit of one OMPL solve (one attempt)."""
    range: float = 0.5
    """[rad] maximum tree extension step (joint-space Euclidean)."""
    motion_check: str = "checker"
    """'checker': OMPL's motions go through ``checker.edge_free``; 'discrete': OMPL samples
    them itself at ``validity_resolution`` (final validation still uses ``edge_free``)."""
    validity_resolution: float = 0.02
    """[rad] OMPL's motion sampling step when ``motion_check == 'discrete'``."""
    simplify: bool = True
    """Shortcut the path (reduceVertices, partialShortcutPath, collapseCloseVertices)."""
    simplify_timeout: float = 1.0
    """[s] wall-clock limit of the shortcutting rounds."""
    simplify_rounds: int = 5
    """Maximum shortcutting rounds (stops early once a round changes nothing)."""
    repair_timeout: float = 1.0
    """[s] limit for re-planning one edge that failed validation (0: no repair)."""
    attempts: int = 2
    """OMPL solves, attempt i seeded with ``seed + i``, until one gives a valid path."""
    seed: int = 0
    """Seed of OMPL's random numbers (``ompl.util.RNG.setSeed(seed + i + 1)``)."""
    limit_tolerance: float = 1e-9
    """[rad] start/goal may exceed the joint limits by this much (the bounds widen to them)."""

    def __post_init__(self) -> None:
        if self.planner not in _PLANNERS:
            raise MotionInputError(f"planner {self.planner!r} unknown; valid: {list(_PLANNERS)}")
        if self.motion_check not in _MOTION_CHECKS:
            raise MotionInputError(f"motion_check {self.motion_check!r}; valid: {_MOTION_CHECKS}")
        for name in ("timeout", "range", "validity_resolution", "simplify_timeout",
                     "repair_timeout", "simplify_rounds", "seed", "limit_tolerance"):
            value, strict = getattr(self, name), name in ("timeout", "range",
                                                          "validity_resolution")
            if not np.isfinite(value) or value < 0 or (strict and value == 0):
                raise MotionInputError(f"{name} must be finite and {'>' if strict else '>='} 0, "
                                       f"got {value}")
        if self.attempts < 1:
            raise MotionInputError(f"attempts must be >= 1, got {self.attempts}")


@dataclass
class PathResult:
    success: bool
    status: str
    """'ok' | 'start_in_collision' | 'goal_in_collision' | 'start_out_of_limits' |
    'goal_out_of_limits' | 'no_path' (every attempt timed out) | 'invalid_path' (validation
    failed and could not be repaired)."""
    waypoints: np.ndarray | None
    """(k, n) [rad] from start to goal; every edge passed ``checker.edge_free``."""
    planning_time: float
    """[s] wall-clock time of the whole call."""
    num_edges_checked: int
    """``checker.edge_free`` calls (OMPL's motion checks included)."""
    raw_waypoints: int
    """Vertices of the planner's path before simplification (2 for the direct edge)."""


class _Counted:
    """The checker with an edge count, seen from OMPL's callbacks: an exception raised inside
    OMPL is stored (re-raised by :meth:`raise_stored`) and counts as invalid. Holds no
    reference to OMPL objects, so the callbacks OMPL keeps make no uncollectable cycle."""

    def __init__(self, checker: ArmChecker, n: int):
        self.checker, self.n, self.edges, self.error = checker, n, 0, None

    def edge_free(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        self.edges += 1
        return bool(self.checker.edge_free(qa, qb))

    def state_valid(self, state) -> bool:
        return self._guard(lambda: self.checker.config_free(_to_q(state, self.n)))

    def motion_valid(self, a, b) -> bool:
        return self._guard(lambda: self.edge_free(_to_q(a, self.n), _to_q(b, self.n)))

    def _guard(self, fn) -> bool:
        if self.error is not None:
            return False
        try:
            return bool(fn())
        except Exception as exc:  # noqa: BLE001 - re-raised by raise_stored()
            self.error = exc
            return False

    def raise_stored(self) -> None:
        """Raise the stored exception, dropping our reference (its traceback reaches OMPL's
        objects, which hold this object: keeping it would make an uncollectable cycle)."""
        error, self.error = self.error, None
        if error is not None:
            raise error


def _to_q(state, n: int) -> np.ndarray:
    return np.array(state[0:n], dtype=float)


class _EdgeValidator(ob.MotionValidator):
    """OMPL motion validator calling ``checker.edge_free``."""

    def __init__(self, si, checker: _Counted):
        super().__init__(si)
        self._checker = checker

    def checkMotion(self, a, b) -> bool:  # noqa: N802 - OMPL's name
        return self._checker.motion_valid(a, b)


class _OmplProblem:
    """Space, space information and simplifier of one attempt (create after seeding)."""

    def __init__(self, checker: _Counted, lo: np.ndarray, hi: np.ndarray,
                 config: PathPlannerConfig):
        self.checker, self.config, self.n = checker, config, lo.size
        self.space = ob.RealVectorStateSpace(self.n)
        bounds = ob.RealVectorBounds(self.n)
        for i in range(self.n):
            bounds.setLow(i, float(lo[i]))
            bounds.setHigh(i, float(hi[i]))
        self.space.setBounds(bounds)
        self.si = ob.SpaceInformation(self.space)
        self.si.setStateValidityChecker(checker.state_valid)
        if config.motion_check == "checker":
            self._validator = _EdgeValidator(self.si, checker)  # kept alive: OMPL holds a pointer
            self.si.setMotionValidator(self._validator)
        else:
            self.si.setStateValidityCheckingResolution(
                config.validity_resolution / self.space.getMaximumExtent())
        self.si.setup()
        self.simplifier = og.PathSimplifier(self.si)

    def to_state(self, q: np.ndarray):
        state = self.si.allocState()  # owned by Python: never freeState() it
        for i in range(self.n):
            state[i] = float(q[i])
        return state

    def from_path(self, path) -> np.ndarray:
        return np.array([_to_q(path.getState(k), self.n) for k in range(path.getStateCount())])

    def solve(self, qa: np.ndarray, qb: np.ndarray, timeout: float,
              should_stop: Callable[[], bool] | None = None) -> np.ndarray | None:
        """(k, n) vertices of an exact solution qa -> qb within ``timeout`` [s] (or until
        ``should_stop`` returns True), else None."""
        setup = og.SimpleSetup(self.si)
        setup.setStartAndGoalStates(self.to_state(qa), self.to_state(qb))
        planner = _PLANNERS[self.config.planner](self.si)
        planner.setRange(self.config.range)
        setup.setPlanner(planner)
        deadline = time.perf_counter() + timeout
        checker = self.checker  # the condition holds no OMPL object: no reference cycle
        stop = should_stop or (lambda: False)
        setup.solve(ob.PlannerTerminationCondition(
            lambda: checker.error is not None or time.perf_counter() > deadline or stop()))
        self.checker.raise_stored()
        if not setup.haveExactSolutionPath():
            return None
        return _pin_ends(self.from_path(setup.getSolutionPath()), qa, qb)

    def shortcut(self, Q: np.ndarray) -> np.ndarray:  # noqa: N803
        """Shortcut ``Q`` (k, n) within the configured rounds and time; ends kept."""
        path = og.PathGeometric(self.si, [self.to_state(q) for q in Q])
        deadline = time.perf_counter() + self.config.simplify_timeout
        for _ in range(self.config.simplify_rounds):
            if time.perf_counter() > deadline:
                break
            changed = self.simplifier.reduceVertices(path)
            changed |= self.simplifier.partialShortcutPath(path)
            if not changed:
                break
        self.simplifier.collapseCloseVertices(path)
        self.checker.raise_stored()
        return _pin_ends(self.from_path(path), Q[0], Q[-1])


def _pin_ends(Q: np.ndarray, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:  # noqa: N803
    """``Q`` starting exactly at ``qa`` and ending exactly at ``qb``, no repeated vertices."""
    Q = np.vstack([qa, Q, qb])  # noqa: N806
    keep = np.concatenate([[True], np.any(Q[1:] != Q[:-1], axis=1)])
    return Q[keep] if keep.sum() >= 2 else np.vstack([qa, qb])


@contextmanager
def _ompl_log_to_python():
    """Route OMPL's messages (written to a temporary file) to :data:`OMPL_LOGGER`."""
    fd, name = tempfile.mkstemp(prefix="ompl_", suffix=".log")
    os.close(fd)
    handler = ou.OutputHandlerFile(name)
    previous_level = ou.getLogLevel()
    ou.useOutputHandler(handler)
    ou.setLogLevel(ou.LogLevel.LOG_INFO)
    try:
        yield
    finally:
        ou.restorePreviousOutputHandler()
        ou.setLogLevel(previous_level)
        del handler  # closes the file
        with open(name, encoding="utf-8", errors="replace") as f:
            lines = f.read().splitlines()
        os.unlink(name)
        for line in lines:
            head, _, _ = line.partition(" ")
            level = _OMPL_LEVELS.get(head)
            if level is not None:
                if _RESEED_MESSAGE in line:  # we re-seed on purpose before every attempt
                    level = logging.DEBUG
                OMPL_LOGGER.log(level, "%s", line)


def _as_q(q, n: int, name: str) -> np.ndarray:
    try:
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise MotionInputError(f"{name} must be {n} joint positions [rad], got {q!r}") from exc
    if q.shape != (n,) or not np.all(np.isfinite(q)):
        raise MotionInputError(f"{name} must be {n} finite joint positions [rad], got {q!r}")
    return q


def _validate(problem: _OmplProblem, checker: _Counted, Q: np.ndarray,  # noqa: N803
              config: PathPlannerConfig) -> np.ndarray | None:
    """``Q`` with every edge passing ``edge_free``; a failing edge is re-planned once."""
    out = [Q[0]]
    for qa, qb in zip(Q[:-1], Q[1:], strict=True):
        if checker.edge_free(qa, qb):
            out.append(qb)
            continue
        LOGGER.debug("edge %d failed validation; re-planning it", len(out) - 1)
        piece = problem.solve(qa, qb, config.repair_timeout) if config.repair_timeout else None
        if piece is None or not all(checker.edge_free(a, b)
                                    for a, b in zip(piece[:-1], piece[1:], strict=True)):
            return None
        out.extend(piece[1:])
    return np.array(out)


def plan_joint_path(checker: ArmChecker, q_start, q_goal,
                    config: PathPlannerConfig = PathPlannerConfig(),
                    should_stop: Callable[[], bool] | None = None) -> PathResult:
    """Collision-free joint-space path ``q_start`` -> ``q_goal`` [rad] (see the module doc).
    ``should_stop`` is read by OMPL's termination condition and between attempts: when it
    returns True the search ends with status ``"stopped"``.

    Raises :class:`MotionInputError` for malformed limits or configurations (shape, NaN);
    collisions, limits and planning failures are reported in ``PathResult.status``.
    """
    t0 = time.perf_counter()
    q_min = np.asarray(checker.q_min, dtype=float).reshape(-1)
    q_max = np.asarray(checker.q_max, dtype=float).reshape(-1)
    n = q_min.size
    if q_max.shape != (n,) or not np.all(np.isfinite(q_min) & np.isfinite(q_max) & (q_min < q_max)):
        raise MotionInputError(f"checker limits must be finite, q_min < q_max: {q_min} / {q_max}")
    qs, qg = _as_q(q_start, n, "q_start"), _as_q(q_goal, n, "q_goal")
    counted = _Counted(checker, n)

    def result(status: str, waypoints=None, raw: int = 0) -> PathResult:
        elapsed = time.perf_counter() - t0
        LOGGER.debug("plan_joint_path: %s in %.3f s, %d edges checked", status, elapsed,
                     counted.edges)
        return PathResult(status == "ok", status, waypoints, elapsed, counted.edges, raw)

    tol = config.limit_tolerance
    for q, which in ((qs, "start"), (qg, "goal")):
        if np.any(q < q_min - tol) or np.any(q > q_max + tol):
            return result(f"{which}_out_of_limits")
    for q, which in ((qs, "start"), (qg, "goal")):
        if not checker.config_free(q):
            return result(f"{which}_in_collision")
    if counted.edge_free(qs, qg):
        return result("ok", np.vstack([qs, qg]), 2)

    lo, hi = np.minimum(q_min, np.minimum(qs, qg)), np.maximum(q_max, np.maximum(qs, qg))
    found = False
    with _ompl_log_to_python():
        for attempt in range(config.attempts):
            if should_stop is not None and should_stop():
                return result(STOPPED)
            ou.RNG.setSeed(int((config.seed + attempt) % (2**32 - 1)) + 1)  # OMPL ignores 0
            problem = _OmplProblem(counted, lo, hi, config)
            raw = problem.solve(qs, qg, config.timeout, should_stop)
            if should_stop is not None and should_stop():
                return result(STOPPED)
            if raw is None:
                LOGGER.info("attempt %d: no path within %.2f s", attempt, config.timeout)
                continue
            found = True
            path = problem.shortcut(raw) if config.simplify else raw
            path = _validate(problem, counted, path, config)
            if path is not None:
                return result("ok", path, len(raw))
            LOGGER.warning("attempt %d: path failed validation and repair", attempt)
    return result("invalid_path" if found else "no_path")
