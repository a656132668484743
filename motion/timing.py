"""Rest-to-rest time parameterisation of Panda joint paths within Franka's limits, at 1 kHz.

A geometric path q(s) through the waypoints (straight segments, or a C2 cubic spline in chord
length) is timed by Drake's TOPPRA under scaled velocity and acceleration limits. TOPPRA's time
law s(t) has piecewise-constant path acceleration (unbounded jerk), so it is replaced by its
moving average over a window of T [s]: an average of values of s stays on the same path, the path
acceleration becomes continuous and, on a straight segment, |q'''| <= 2 max|q''| / T. The 1 kHz
command samples are then verified with :func:`check_command_stream` against the full limits and,
on a violation, the path is retimed with smaller fractions. 'polyline' times each straight
segment rest-to-rest (the robot stops at every interior waypoint), so the collision-checked edges
are followed exactly.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.optimization import CalcGridPointsOptions, Toppra, ToppraDiscretization
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia, UnitInertia

from motion.errors import MotionInputError
from motion.limits import FrankaLimits, LimitCheck, check_command_stream
from motion.trajectory import Segment, Spline, TimedTrajectory, TimeLaw

_LOG = logging.getLogger(__name__)

TIMING_STATUSES = ("ok", "waypoint_outside_joint_limits", "path_outside_joint_limits",
                   "toppra_failed", "limit_violation")
PATH_KINDS = ("polyline", "smooth")


class TimingInputError(MotionInputError):
    """Waypoints or options given to :func:`time_joint_path` are malformed (shape, NaN, kind)."""


@dataclass(frozen=True)
class TimingConfig:
    """velocity_fraction, acceleration_fraction, jerk_fraction [-]: share of Franka's dq, ddq,
    dddq limits that TOPPRA and the smoothing window aim for (margin for tracking error and the
    hand's payload; the 1 kHz stream is verified against the full limits); sample_period [s]:
    command period; grid_max_err [-], grid_max_iter, grid_max_seg_length [rad of path length],
    grid_min_points: Drake's CalcGridPoints options (path knots are always added);
    grid_min_spacing [rad]: closer grid points are merged; min_toppra_length [rad]: shorter
    paths get an analytic bang-bang law (TOPPRA's output degenerates on paths of ~1e-6 rad and
    Drake then aborts the process);
    min_smoothing_window [s]: shortest moving-average window of s(t) (longer if the jerk
    fraction needs it); window_safety [-]: factor on the window the jerk bound needs;
    check_fraction [-]: share of Franka's dq, ddq, dddq limits the 1 kHz stream must respect
    (1: the limits themselves; TOPPRA meets its fractions at grid points only and smoothing a
    curved path can exceed them a little, so 'smooth' paths may reach ~1.3x the fractions);
    max_retries: retimings with all fractions times retry_scale [-] after a violation;
    spline_knot_spacing [rad]: a 'smooth' waypoint this close to the previous knot is dropped
    ('polyline' drops only exact repeats); spline_boundary: scipy CubicSpline bc_type;
    deviation_samples: samples per spline interval for the deviation and joint-limit checks."""

    velocity_fraction: float = 0.5
    acceleration_fraction: float = 0.4
    jerk_fraction: float = 0.4
    sample_period: float = 1e-3
    grid_max_err: float = 1e-3
    grid_max_iter: int = 100
    grid_max_seg_length: float = 0.05
    grid_min_points: int = 50
    grid_min_spacing: float = 1e-5
    min_toppra_length: float = 1e-3
    min_smoothing_window: float = 0.02
    window_safety: float = 1.5
    check_fraction: float = 1.0
    max_retries: int = 3
    retry_scale: float = 0.7
    spline_knot_spacing: float = 1e-4
    spline_boundary: str = "not-a-knot"
    deviation_samples: int = 32

    def __post_init__(self) -> None:
        fractions = (self.velocity_fraction, self.acceleration_fraction, self.jerk_fraction,
                     self.check_fraction)
        if not all(0 < f <= 1 for f in fractions) or not 0 < self.retry_scale < 1:
            raise TimingInputError("TimingConfig: fractions must be in (0, 1], retry_scale in "
                                   "(0, 1)")
        if min(self.sample_period, self.min_smoothing_window, self.window_safety) <= 0:
            raise TimingInputError("TimingConfig: periods, windows and factors must be > 0")


@dataclass(frozen=True)
class TimingResult:
    """success; status: one of TIMING_STATUSES; trajectory (None on failure); wall_time [s];
    message: details of a failure; path_deviation [rad]: largest distance of a 'smooth' path from
    the waypoint polyline (0 for 'polyline'); attempts: timings tried; check: the 1 kHz check of
    the last attempt (ratios relative to the limits scaled by check_fraction)."""

    success: bool
    status: str
    trajectory: TimedTrajectory | None
    wall_time: float
    message: str = ""
    path_deviation: float = 0.0
    attempts: int = 0
    check: LimitCheck | None = None


@functools.cache
def _plant(n_joints: int) -> MultibodyPlant:
    """A chain of n revolute joints: TOPPRA needs a plant, joint limits use only its size."""
    plant = MultibodyPlant(0.0)
    inertia = SpatialInertia(1.0, np.zeros(3), UnitInertia.SolidSphere(0.1))
    frame = plant.world_frame()
    for i in range(n_joints):
        body = plant.AddRigidBody(f"link{i}", inertia)
        plant.AddJoint(RevoluteJoint(f"joint{i}", frame, body.body_frame(), [0.0, 0.0, 1.0]))
        frame = body.body_frame()
    plant.Finalize()
    return plant


def _toppra(path, limits: FrankaLimits, config: TimingConfig):
    """TOPPRA's breaks t [s], s [rad] and sd [rad/s] under limits' dq and ddq, or None."""
    trajectory = path.drake()  # TOPPRA keeps a reference: must outlive it
    options = CalcGridPointsOptions(max_err=config.grid_max_err, max_iter=config.grid_max_iter,
                                    max_seg_length=config.grid_max_seg_length,
                                    min_points=config.grid_min_points)
    grid = np.union1d(Toppra.CalcGridPoints(trajectory, options), path.knots)
    grid = grid[np.concatenate([[True], np.diff(grid) > config.grid_min_spacing])]
    grid[-1] = path.length
    for discretization in (ToppraDiscretization.kInterpolation,
                           ToppraDiscretization.kCollocation):  # the latter where the first fails
        toppra = Toppra(trajectory, _plant(limits.n_joints), grid)
        toppra.AddJointVelocityLimit(-limits.dq_max, limits.dq_max)
        toppra.AddJointAccelerationLimit(-limits.ddq_max, limits.ddq_max, discretization)
        law = toppra.SolvePathParameterization()
        if law is not None:
            break
        _LOG.debug("TOPPRA with %s failed", discretization)
    else:
        return None
    t = np.asarray(law.get_segment_times())
    return t, law.vector_values(t)[0], law.derivative(1).vector_values(t)[0]


def _time_law(path, limits: FrankaLimits, config: TimingConfig) -> TimeLaw | None:
    """Rest-to-rest law within limits' dq and ddq, smoothed for their dddq; None if TOPPRA
    fails. A path shorter than min_toppra_length (a straight segment) gets the bang-bang law at
    the largest path acceleration, whose peak speed is far below any velocity limit."""
    if path.length < config.min_toppra_length:
        slope = np.abs(path.derivative(np.zeros(1), 1)[0])
        accel = float(np.min(limits.ddq_max / np.maximum(slope, 1e-300)))
        tau = math.sqrt(path.length / accel)
        t, s, sd = (np.array([0.0, tau, 2 * tau]), np.array([0.0, path.length / 2, path.length]),
                    np.array([0.0, accel * tau, 0.0]))
    else:
        law = _toppra(path, limits, config)
        if law is None:
            return None
        t, s, sd = law
    sd = np.maximum(sd, 0.0)
    s[0], s[-1], sd[0], sd[-1] = 0.0, path.length, 0.0, 0.0
    a = np.diff(sd) / np.diff(t)
    qdd = [path.derivative(s[k], 2) * sd[k, None] ** 2 + path.derivative(s[k], 1) * a[:, None]
           for k in (slice(None, -1), slice(1, None))]  # both ends of every law segment
    needed = 2.0 * max(float(np.max(np.abs(x) / limits.dddq_max)) for x in qdd)
    return TimeLaw(t, s, sd, max(config.min_smoothing_window, config.window_safety * needed))


def _waypoints(waypoints, n_joints: int, kind: str) -> np.ndarray:
    """Waypoints as a float (n, n_joints) array; TimingInputError if malformed."""
    if kind not in PATH_KINDS:
        raise TimingInputError(f"kind must be one of {PATH_KINDS}, got {kind!r}")
    W = np.asarray(waypoints, dtype=float)
    if W.ndim != 2 or W.shape[1] != n_joints or W.shape[0] < 1:
        raise TimingInputError(f"waypoints must be (n, {n_joints}) with n >= 1, got {W.shape}")
    if not np.all(np.isfinite(W)):
        raise TimingInputError("waypoints must be finite (NaN or inf given)")
    return W


def _drop_duplicates(W: np.ndarray, tolerance: float) -> np.ndarray:
    """W without waypoints within tolerance [rad] of the previous kept one (exact repeats if
    0); W[-1] replaces its near-duplicate predecessor so the path still ends exactly there."""
    kept = [W[0]]
    for w in W[1:]:
        if np.linalg.norm(w - kept[-1]) > tolerance:
            kept.append(w)
    if len(kept) > 1:
        kept[-1] = W[-1]
    return np.array(kept)


def _paths(W: np.ndarray, kind: str, config: TimingConfig):
    """Pieces of the geometric path, the waypoints they use, the largest distance [rad] of a
    spline from the chord of each interval and samples of the spline. 'smooth' falls back to
    the polyline for paths shorter than min_toppra_length or without two distinct knots."""
    if kind == "smooth" and np.sum(np.linalg.norm(np.diff(W, axis=0), axis=1)) >= \
            config.min_toppra_length:
        knots = _drop_duplicates(W, config.spline_knot_spacing)
        if len(knots) > 1 and np.all(np.linalg.norm(np.diff(knots, axis=0), axis=1) > 0):
            spline = Spline(knots, config.spline_boundary)
            u = np.linspace(0.0, 1.0, config.deviation_samples + 1)
            s = (spline.knots[:-1, None] + np.diff(spline.knots)[:, None] * u).ravel()
            q = spline.value(s).reshape(len(knots) - 1, u.size, -1)
            chord, offset = np.diff(knots, axis=0)[:, None], q - knots[:-1, None]
            along = np.clip(np.sum(offset * chord, axis=2, keepdims=True)
                            / np.sum(chord**2, axis=2, keepdims=True), 0.0, 1.0)
            deviation = float(np.max(np.linalg.norm(offset - along * chord, axis=2)))
            return [spline], knots, deviation, q.reshape(-1, W.shape[1])
    return [Segment(a, b) for a, b in zip(W[:-1], W[1:], strict=True)], W, 0.0, W


def time_joint_path(waypoints, config: TimingConfig | None = None,
                    limits: FrankaLimits | None = None, kind: str = "polyline") -> TimingResult:
    """Rest-to-rest timing of the joint path through waypoints (n, 7) [rad].

    kind 'polyline': straight segments followed exactly, stopping at each interior waypoint;
    'smooth': a C2 cubic spline through the waypoints by chord length (for densely spaced
    waypoints), its largest deviation from the polyline reported. limits: Panda's if None.
    Waypoints outside the position limits give status 'waypoint_outside_joint_limits' and no
    trajectory; a single waypoint (or all equal) gives a trajectory of duration 0 that holds it.
    Raises TimingInputError for a malformed array, NaN or an unknown kind. Deterministic.
    """
    start = time.perf_counter()
    config = TimingConfig() if config is None else config
    limits = FrankaLimits.panda() if limits is None else limits
    W = _waypoints(waypoints, limits.n_joints, kind)
    checked = limits.scaled(config.check_fraction, config.check_fraction, config.check_fraction)

    def result(success: bool, status: str, trajectory=None, **kwargs) -> TimingResult:
        check = kwargs.get("check")
        if success and trajectory is not None and check is not None and check.success:
            trajectory.checked_period = config.sample_period  # streamable at this period
        return TimingResult(success, status, trajectory, time.perf_counter() - start, **kwargs)

    outside = np.flatnonzero(np.any((W < limits.q_min) | (W > limits.q_max), axis=1))
    if outside.size:
        return result(False, "waypoint_outside_joint_limits",
                      message=f"waypoints {outside.tolist()} outside the joint limits")
    W = _drop_duplicates(W, 0.0)
    if len(W) == 1:
        hold = TimedTrajectory([], W[0], W[0])
        return result(True, "ok", hold, check=check_command_stream(
            *hold.sample(config.sample_period), checked, dt=config.sample_period))
    paths, W, deviation, q = _paths(W, kind, config)
    if np.any((q < limits.q_min) | (q > limits.q_max)):
        return result(False, "path_outside_joint_limits", path_deviation=deviation,
                      message="the spline through the waypoints leaves the joint limits")
    scale, check = 1.0, None
    for attempt in range(1, config.max_retries + 2):
        scaled = limits.scaled(config.velocity_fraction * scale,
                               config.acceleration_fraction * scale, config.jerk_fraction * scale)
        laws = [_time_law(path, scaled, config) for path in paths]
        if any(law is None for law in laws):
            return result(False, "toppra_failed", path_deviation=deviation, attempts=attempt,
                          message="TOPPRA found no parameterisation")
        trajectory = TimedTrajectory(list(zip(paths, laws, strict=True)), W[0], W[-1])
        check = check_command_stream(*trajectory.sample(config.sample_period), checked,
                                     dt=config.sample_period)
        if check.success:
            return result(True, "ok", trajectory, path_deviation=deviation, attempts=attempt,
                          check=check)
        if check.violation == "position":
            return result(False, "path_outside_joint_limits", path_deviation=deviation,
                          attempts=attempt, check=check, message=check.status)
        _LOG.debug("timing attempt %d at scale %.3f failed: %s", attempt, scale, check.status)
        scale *= config.retry_scale
    _LOG.warning("time_joint_path: limits still exceeded after retries: %s", check.status)
    return result(False, "limit_violation", path_deviation=deviation,
                  attempts=config.max_retries + 1, check=check, message=check.status)
