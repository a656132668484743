"""The close-hand sweep of ``planner.close_hand`` compiled (numba), one finger at a time.

Every finger of every grasp closes independently, so the kernel runs each one's steps to the
end instead of advancing all of them in lockstep, with the same coarse-to-fine queries (cluster
bounds first, then the samples of near clusters), the same conservative steps and the same stop
rules. Distances come from ``planner.sdf_kernel`` (float64; the numpy sweep samples the grid in
float32), so both close to the same joints up to that rounding (tested).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planner.sdf_kernel import distance_at
from planner.transform_kernel import compose

_COUPLED, _DISTAL, _DONE = 0, 1, 2
# Indices into close_hand.STOP_REASONS.
_DISTAL_CONTACT, _BREAKAWAY_CONTACT, _BREAKAWAY_LIMIT, _JOINT_LIMIT, _START_IN, _ITER_LIMIT = \
    0, 1, 2, 3, 4, 5


@njit(cache=True)
def _rotation(axis, angle, out):
    """4 x 4 rotation by ``angle`` about the unit ``axis``."""
    x, y, z = axis[0], axis[1], axis[2]
    s, c = math.sin(angle), math.cos(angle)
    v = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + x * x * v, x * y * v - z * s, x * z * v + y * s
    out[1, 0], out[1, 1], out[1, 2] = y * x * v + z * s, c + y * y * v, y * z * v - x * s
    out[2, 0], out[2, 1], out[2, 2] = z * x * v - y * s, z * y * v + x * s, c + z * z * v
    out[0, 3] = out[1, 3] = out[2, 3] = 0.0
    out[3, 0] = out[3, 1] = out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True)
def _finger_poses(X_OK, X_PJ0, axis0, X_JC0, X_PJ1, axis1, X_JC1, qp, qd, T_prox, T_dist,
                  R, A, B):
    """Proximal and distal link poses at joints (qp, qd); R, A, B: 4 x 4 work arrays."""
    compose(X_OK, X_PJ0, A)
    _rotation(axis0, qp, R)
    compose(A, R, B)
    compose(B, X_JC0, T_prox)
    compose(T_prox, X_PJ1, A)
    _rotation(axis1, qd, R)
    compose(A, R, B)
    compose(B, X_JC1, T_dist)


@njit(cache=True, inline="always")
def _point_distance(T, p, grid, origin, spacing, plane, use_plane):
    """Distance of link point p (posed by T) to the object, or to the plane when nearer."""
    x = T[0, 0] * p[0] + T[0, 1] * p[1] + T[0, 2] * p[2] + T[0, 3]
    y = T[1, 0] * p[0] + T[1, 1] * p[1] + T[1, 2] * p[2] + T[1, 3]
    z = T[2, 0] * p[0] + T[2, 1] * p[1] + T[2, 2] * p[2] + T[2, 3]
    d = distance_at(grid, origin, spacing, x, y, z)
    if use_plane:
        d = min(d, plane[0] * x + plane[1] * y + plane[2] * z + plane[3])
    return d


@njit(cache=True)
def _close_one(X_OK, qp, qd, up_p, up_d, coupling, X_PJ0, axis0, X_JC0, X_PJ1, axis1, X_JC1,
               pc, prad, plever, pmember, ppts, r_p, dc, drad, dlever, dlever_p, dmember, dpts,
               r_d, r_dp, grid, origin, spacing, plane, use_plane, stop, pen_tol, max_step,
               max_iterations, fine_margin):
    """One finger's sweep (``close_hand._iterate`` for a single row): (qp, qd, reason)."""
    T_prox = np.empty((4, 4))
    T_dist = np.empty((4, 4))
    R, A, B = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    Kp, Kd = len(pc), len(dc)
    gap_p = np.empty(Kp)
    gap_d = np.empty(Kd)
    near_p = np.empty(Kp, dtype=np.bool_)
    near_d = np.empty(Kd, dtype=np.bool_)
    d_p = np.empty(len(ppts))
    d_d = np.empty(len(dpts))
    target = 0.5 * stop
    phase, reason = _COUPLED, _ITER_LIMIT
    for it in range(max_iterations):
        if phase == _DONE:
            break
        _finger_poses(X_OK, X_PJ0, axis0, X_JC0, X_PJ1, axis1, X_JC1, qp, qd, T_prox, T_dist,
                      R, A, B)
        any_near = False
        for c in range(Kp):
            gap_p[c] = _point_distance(T_prox, pc[c], grid, origin, spacing, plane,
                                       use_plane) - prad[c]
            near_p[c] = gap_p[c] <= stop + fine_margin
            any_near |= near_p[c]
        for c in range(Kd):
            gap_d[c] = _point_distance(T_dist, dc[c], grid, origin, spacing, plane,
                                       use_plane) - drad[c]
            near_d[c] = gap_d[c] <= stop + fine_margin
            any_near |= near_d[c]
        dp_min, dd_min = np.inf, np.inf
        if any_near:
            for s in range(len(ppts)):
                d_p[s] = (_point_distance(T_prox, ppts[s], grid, origin, spacing, plane,
                                          use_plane) if near_p[pmember[s]] else np.inf)
                dp_min = min(dp_min, d_p[s])
            for s in range(len(dpts)):
                d_d[s] = (_point_distance(T_dist, dpts[s], grid, origin, spacing, plane,
                                          use_plane) if near_d[dmember[s]] else np.inf)
                dd_min = min(dd_min, d_d[s])
        coupled = phase == _COUPLED
        moving_min = min(dp_min, dd_min) if coupled else dd_min
        if it == 0 and moving_min < -pen_tol:
            phase, reason = _DONE, _START_IN
            break
        touch_prox = coupled and dp_min <= stop
        if dd_min <= stop:
            reason = _DISTAL_CONTACT if coupled else _BREAKAWAY_CONTACT
            phase = _DONE
            break
        if touch_prox:
            phase = _DISTAL
        coupled = phase == _COUPLED
        rate_d = (coupling if qd < up_d else 0.0) if coupled else 1.0
        rate_p = 1.0 if coupled else 0.0
        step_p, step_d = np.inf, np.inf
        for c in range(Kp):
            if coupled and not near_p[c]:
                step_p = min(step_p, (gap_p[c] - target) / max(plever[c], 1e-9))
        for c in range(Kd):
            if not near_d[c]:
                lever = rate_p * dlever_p[c] + rate_d * dlever[c]
                step_d = min(step_d, (gap_d[c] - target) / max(lever, 1e-9))
        if any_near:
            if coupled:
                for s in range(len(ppts)):
                    step_p = min(step_p, (d_p[s] - target) / max(r_p[s], 1e-9))
            for s in range(len(dpts)):
                lever = rate_p * r_dp[s] + rate_d * r_d[s]
                step_d = min(step_d, (d_d[s] - target) / max(lever, 1e-9))
        if not coupled:
            step_p = np.inf
        step = min(max(min(step_p, step_d), 0.0), max_step)
        qp = min(qp + rate_p * step, up_p)
        qd = min(qd + rate_d * step, up_d)
        if coupled and qp >= up_p:
            phase, reason = _DISTAL, _JOINT_LIMIT
        elif not coupled and qd >= up_d:
            phase = _DONE
            if reason != _JOINT_LIMIT:
                reason = _BREAKAWAY_LIMIT
    return qp, qd, reason


@njit(cache=True)
def close_fingers(X_OK, finger, qp, qd, up_p, up_d, coupling, X_PJ0, axis0, X_JC0, X_PJ1,
                  axis1, X_JC1, pc, prad, plever, pmember, ppts, r_p, dc, drad, dlever, dlever_p,
                  dmember, dpts, r_d, r_dp, grid, origin, spacing, plane, use_plane, config):
    """All N finger rows (X_OK: N x 4 x 4 knuckle poses, finger: N indices 0-2, qp / qd: N
    start joints; per-finger tables stacked finger first, as ``close_hand._Fingers``; with
    ``use_plane`` the half-space below ``plane`` stops fingers too): closed (qp, qd) and stop
    reasons. config: stop distance, penetration tolerance, max step, max iterations, fine
    margin."""
    N = len(finger)
    out_p, out_d = np.empty(N), np.empty(N)
    reasons = np.empty(N, dtype=np.int64)
    for r in range(N):
        k = finger[r]
        out_p[r], out_d[r], reasons[r] = _close_one(
            X_OK[r], qp[r], qd[r], up_p[k], up_d[k], coupling[k], X_PJ0[k], axis0[k], X_JC0[k],
            X_PJ1[k], axis1[k], X_JC1[k], pc[k], prad[k], plever[k], pmember[k], ppts[k],
            r_p[k], dc[k], drad[k], dlever[k], dlever_p[k], dmember[k], dpts[k], r_d[k],
            r_dp[k], grid, origin, spacing, plane, use_plane, config[0], config[1], config[2],
            int(config[3]), config[4])
    return out_p, out_d, reasons
