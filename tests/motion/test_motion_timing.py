"""Time parameterisation of Panda joint paths: every 1 kHz command stream within Franka's limits."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cell.panda import PANDA_READY_Q
from motion.errors import MotionError
from motion.limits import CommandStreamError, FrankaLimits, check_command_stream
from motion.timing import TimingConfig, TimingInputError, time_joint_path

LIMITS = FrankaLimits.panda()
READY = np.array(PANDA_READY_Q)
DT = 1e-3
PROPERTY = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])


def _configurations(n: int) -> st.SearchStrategy[np.ndarray]:
    """n joint configurations uniformly within (and on) the position limits."""
    unit = st.floats(0.0, 1.0, allow_nan=False)
    return st.lists(unit, min_size=7 * n, max_size=7 * n).map(lambda u: np.clip(
        LIMITS.q_min + np.reshape(u, (n, 7)) * (LIMITS.q_max - LIMITS.q_min), LIMITS.q_min,
        LIMITS.q_max))


def _polyline_distance(Q: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Distance [rad] of every sample to the nearest segment of the polyline W."""
    best = np.full(len(Q), np.inf)
    for a, b in zip(W[:-1], W[1:], strict=True):
        d = b - a
        u = np.clip((Q - a) @ d / max(d @ d, 1e-300), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(Q - a - u[:, None] * d, axis=1))
    return best


def _timed_ok(W: np.ndarray, kind: str = "polyline", **config):
    result = time_joint_path(W, TimingConfig(**config), kind=kind)
    assert result.success, (result.status, result.message)
    t, Q = result.trajectory.sample(DT)
    check = check_command_stream(t, Q, LIMITS, dt=DT)
    assert check.success, check.status
    assert np.array_equal(Q[0], W[0]) and np.array_equal(Q[-1], W[-1])
    return result, t, Q


def _stream(jerk: np.ndarray, q0: np.ndarray = READY) -> tuple[np.ndarray, np.ndarray]:
    """Stream whose backward differences are the given jerk (n, 7) [rad/s^3], from rest."""
    v = np.cumsum(np.cumsum(jerk, axis=0) * DT, axis=0) * DT
    return np.arange(len(jerk)) * DT, q0 + np.cumsum(v, axis=0) * DT


# --- the checker can fail ------------------------------------------------------------------

def test_checker_passes_rest_and_reports_ratios():
    check = check_command_stream(np.arange(10) * DT, np.tile(READY, (10, 1)))
    assert check.success and check.status == "ok" and check.first_violation is None
    assert check.velocity_ratio == check.acceleration_ratio == check.jerk_ratio == 0.0
    assert 0 < check.position_ratio < 1 and set(check.ratios) == {"position", "velocity",
                                                                   "acceleration", "jerk"}


def test_checker_velocity_step():
    Q = np.tile(READY, (20, 1))
    Q[10:, 2] += 0.003  # 3 rad/s for one sample, joint 3
    check = check_command_stream(np.arange(20) * DT, Q, end_at_rest=False)
    assert not check.success and check.violation == "velocity" and check.first_violation == 10
    assert check.status.startswith("velocity_limit joint 3 at t=0.010 s (3 > 2.175 rad/s)")


def test_checker_velocity_ramp_within_acceleration_and_jerk():
    jerk = np.zeros((400, 7))
    jerk[1:3, 0] = 5000.0  # 10 rad/s^2 after 2 ms, then constant: over 2.175 rad/s at ~0.22 s
    check = check_command_stream(*_stream(jerk), end_at_rest=False)
    assert check.violation == "velocity" and check.status.startswith("velocity_limit joint 1")
    assert check.acceleration_ratio < 1 and check.jerk_ratio < 1 and check.first_violation > 200


def test_checker_acceleration_step():
    jerk = np.zeros((30, 7))
    jerk[5:8, 1] = 3000.0  # joint 2 reaches 9 > 7.5 rad/s^2 with jerk 3000 < 3750 rad/s^3
    check = check_command_stream(*_stream(jerk), end_at_rest=False)
    assert check.violation == "acceleration" and check.first_violation == 7
    assert check.status.startswith("acceleration_limit joint 2") and check.jerk_ratio < 1
    assert check.status.endswith("> 7.5 rad/s^2)")


def test_checker_jerk_step():
    jerk = np.zeros((30, 7))
    jerk[4, 1] = 5000.0  # an acceleration step of 5 rad/s^2 (< 7.5) in one ms on joint 2
    check = check_command_stream(*_stream(jerk), end_at_rest=False)
    assert check.violation == "jerk" and check.first_violation == 4
    assert check.status.startswith("jerk_limit joint 2 at t=0.004 s (5000 > 3750 rad/s^3)")
    assert check.acceleration_ratio < 1 and check.velocity_ratio < 1


def test_checker_position_outside_limits():
    Q = np.tile(READY, (5, 1))
    Q[3, 3] = 0.0  # joint 4's upper limit is -0.0698 rad
    check = check_command_stream(np.arange(5) * DT, Q)
    assert check.violation == "position" and check.first_violation == 3
    assert check.status.startswith("position_limit joint 4") and check.position_ratio > 1


def test_checker_abrupt_start_and_stop_count():
    Q = READY + np.arange(50)[:, None] * DT * 0.1 * np.eye(7)[0]  # 0.1 rad/s from the first ms
    t = np.arange(50) * DT
    start = check_command_stream(t, Q)
    assert start.violation == "acceleration" and start.first_violation == 1
    moving = check_command_stream(t, Q, q_prev=Q[0] - np.array([[3], [2], [1]]) * 1e-4 *
                                  np.eye(7)[0], end_at_rest=False)
    assert moving.success, moving.status
    stop = check_command_stream(t, Q, q_prev=Q[0] - np.array([[3], [2], [1]]) * 1e-4 *
                                np.eye(7)[0])
    assert stop.violation == "acceleration" and stop.first_violation == 50  # first rest sample


def test_checker_rejects_bad_streams():
    Q = np.tile(READY, (5, 1))
    with pytest.raises(CommandStreamError):
        check_command_stream(np.array([0, 1, 2, 4, 5]) * DT, Q)
    with pytest.raises(CommandStreamError):
        check_command_stream(np.arange(5) * 2 * DT, Q)
    Q[2, 0] = np.nan
    with pytest.raises(CommandStreamError):
        check_command_stream(np.arange(5) * DT, Q)
    with pytest.raises(CommandStreamError):
        check_command_stream(np.arange(5) * DT, Q[:, :6])
    assert issubclass(CommandStreamError, MotionError)


def test_scaled_limits():
    scaled = LIMITS.scaled(0.5, 0.25, 0.1)
    assert np.allclose(scaled.dq_max, 0.5 * LIMITS.dq_max)
    assert np.allclose(scaled.ddq_max, 0.25 * LIMITS.ddq_max)
    assert np.allclose(scaled.dddq_max, 0.1 * LIMITS.dddq_max)
    assert np.array_equal(scaled.q_min, LIMITS.q_min) and not LIMITS.dq_max.flags.writeable


# --- property tests: plans satisfy every limit at 1 kHz ------------------------------------

@settings(max_examples=200, **PROPERTY)
@given(_configurations(2))
def test_random_start_goal_pairs_within_limits(W):
    result, t, Q = _timed_ok(W)
    assert np.max(_polyline_distance(Q, W)) < 1e-9
    assert np.all(np.diff(t) > 0) and t[-1] >= result.trajectory.duration


@settings(max_examples=40, **PROPERTY)
@given(st.integers(3, 6).flatmap(_configurations))
def test_random_multi_waypoint_polylines(W):
    result, _, Q = _timed_ok(W)
    trajectory = result.trajectory
    distinct = W[np.concatenate([[True], np.any(np.diff(W, axis=0) != 0, axis=1)])]
    if len(distinct) > 1:  # stops exactly at every waypoint
        assert np.array_equal(trajectory.value(trajectory.breaks), distinct)
    assert np.max(_polyline_distance(Q, W)) < 1e-9
    for w in W[1:-1]:
        assert np.min(np.linalg.norm(Q - w, axis=1)) < 1e-5


@settings(max_examples=40, **PROPERTY)
@given(st.integers(20, 80), st.lists(st.floats(-0.4, 0.4), min_size=21, max_size=21))
def test_smooth_dense_waypoints(n, coefficients):
    c = np.reshape(coefficients, (3, 7))
    lam = np.linspace(0.0, 1.0, n)[:, None]
    centre = (LIMITS.q_min + LIMITS.q_max) / 2
    W = centre + lam * c[0] + np.sin(np.pi * lam) * c[1] + 0.2 * np.sin(3 * np.pi * lam) * c[2]
    result, _, Q = _timed_ok(W, kind="smooth")
    assert 0.0 <= result.path_deviation < 0.01
    # path_deviation is sampled (32 points per interval): within 2 % of the 1 kHz samples' one
    assert np.max(_polyline_distance(Q, W)) <= 1.02 * result.path_deviation + 1e-9


# --- examples ------------------------------------------------------------------------------

def test_one_radian_move_of_joint_1_is_near_time_optimal():
    goal = READY + np.eye(7)[0]
    result, _, _ = _timed_ok(np.array([READY, goal]))
    v, a = 0.5 * LIMITS.dq_max[0], 0.4 * LIMITS.ddq_max[0]
    trapezoid = 1.0 / v + v / a  # time-optimal rest-to-rest at the scaled limits [s]
    window = TimingConfig().min_smoothing_window
    assert result.trajectory.duration == pytest.approx(trapezoid + window, abs=5e-3)
    assert result.attempts == 1 and result.check.velocity_ratio == pytest.approx(0.5, abs=1e-6)


def test_trajectory_value_is_clamped_and_vectorised():
    result, _, _ = _timed_ok(np.array([READY, READY + 0.2]))
    trajectory = result.trajectory
    assert trajectory.value(0.3).shape == (7,) and trajectory.value(np.zeros(4)).shape == (4, 7)
    assert np.array_equal(trajectory.value(-1.0), trajectory.q_start)
    assert np.array_equal(trajectory.value(trajectory.duration + 5), trajectory.q_end)


def test_retry_with_smaller_fractions_and_typed_failure():
    # Without smoothing, the bang-bang switch of a short move is an acceleration step of
    # 2 * 0.4 * ddq_max in 1 ms: jerk 1.6 dddq_max; retries at 0.7 and 0.49 bring it to 0.78.
    W = np.array([READY, READY + 0.1])
    unsmoothed = dict(min_smoothing_window=1e-9, window_safety=1e-9)
    retried, _, _ = _timed_ok(W, **unsmoothed)
    assert retried.attempts >= 2
    failed = time_joint_path(W, TimingConfig(max_retries=0, **unsmoothed))
    assert failed.status == "limit_violation" and failed.trajectory is None
    assert failed.attempts == 1 and failed.check.violation == "jerk"
    assert failed.message == failed.check.status
    cruise = np.array([READY, READY + np.eye(7)[0]])  # reaches 0.5 of the velocity limit
    strict, _, _ = _timed_ok(cruise, check_fraction=0.45)
    assert strict.attempts == 2  # ratios are relative to the checked (0.45 x) limits
    assert strict.check.velocity_ratio == pytest.approx(0.5 * 0.7 / 0.45, abs=1e-6)


def test_tiny_and_short_moves():
    for step in (1e-12, 1e-7, 1e-4, 2e-3):
        _timed_ok(np.array([READY, READY + step * np.eye(7)[6]]))
        _timed_ok(np.array([READY, READY + step * np.eye(7)[6]]), kind="smooth")


def test_start_equals_goal_holds():
    for W in (READY[None], np.array([READY, READY, READY])):
        result = time_joint_path(W)
        assert result.success and result.trajectory.duration == 0.0 and result.check.success
        t, Q = result.trajectory.sample()
        assert t.tolist() == [0.0] and np.array_equal(Q, READY[None])


def test_repeated_waypoints_are_skipped():
    a, b, c = READY, READY + 0.1, READY - 0.1
    result, _, Q = _timed_ok(np.array([a, a, b, b, b, c, c]))
    assert len(result.trajectory.breaks) == 3
    assert np.max(_polyline_distance(Q, np.array([a, b, c]))) < 1e-9


def test_waypoints_outside_limits_fail_without_trajectory():
    W = np.array([READY, READY + 0.1, READY])
    W[1, 3] = 0.0
    for kind in ("polyline", "smooth"):
        result = time_joint_path(W, kind=kind)
        assert not result.success and result.trajectory is None
        assert result.status == "waypoint_outside_joint_limits"


def test_smooth_spline_leaving_limits_fails():
    top = LIMITS.q_max[0]
    W = np.tile(READY, (4, 1))
    W[:, 0] = [top - 0.3, top - 0.1, top, top - 0.3]
    W[:, 1] += np.arange(4) * 0.1
    result = time_joint_path(W, kind="smooth")
    assert not result.success and result.status == "path_outside_joint_limits"
    _timed_ok(W)  # the polyline through the same waypoints stays inside


def test_malformed_inputs_raise_typed_errors():
    W = np.array([READY, READY + 0.1])
    bad = W.copy()
    bad[1, 2] = np.nan
    for args, kwargs in (((bad,), {}), ((W[:, :6],), {}), ((np.zeros((0, 7)),), {}),
                         ((W,), {"kind": "spline"})):
        with pytest.raises(TimingInputError):
            time_joint_path(*args, **kwargs)
    with pytest.raises(TimingInputError):
        TimingConfig(velocity_fraction=0.0)
    assert issubclass(TimingInputError, MotionError)


def test_timing_is_deterministic():
    W = np.array([READY, READY + 0.5, READY - 0.3 * np.eye(7)[1]])
    for kind in ("polyline", "smooth"):
        first = time_joint_path(W, kind=kind).trajectory.sample()[1]
        assert np.array_equal(first, time_joint_path(W, kind=kind).trajectory.sample()[1])
