"""Close-hand (GraspIt!'s autoGrasp, kinematically) for all fingers of many grasps at once.

Spread stays fixed. Each finger closes its proximal joint with the distal joint following at the
SDF's coupling ratio (the TorqueSwitch before breakaway) until a finger link touches the object
or the proximal joint reaches its limit. If the proximal link made the contact (or hit its
limit) the distal joint keeps closing alone (breakaway) until it touches or reaches its limit; a
contact on the distal link stops the finger. Motion uses conservative advancement: each step
turns the joints by the largest angle that moves no surface sample farther than its distance to
the object (per-sample lever arms about the joint axes), so samples never enter the object; the
finger stops once it is within ``stop_distance``.

The fingers are independent: the compiled kernel (``planner.close_hand_kernel``, the default)
sweeps one finger at a time to its end; the numpy reference advances all B x 3 fingers in
lockstep. Both query coarse to fine (:mod:`planner.proximity`): each link's sample clusters are
queried first; a cluster whose lower distance bound is within
``fine_margin`` of the stop distance has its samples queried, a farther one enters the step with
its bound and its largest lever arm, which never allows more than its samples would.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner import close_hand_kernel
from planner.errors import GraspInputError
from planner.hand import PlannerHand, check_grasps
from planner.proximity import masked_distances, sample_distances, transform_points
from planner.sdf_grid import ObjectSdf

STOP_REASONS = ("distal_contact", "breakaway_distal_contact", "breakaway_distal_limit",
                "joint_limit", "start_in_collision", "iteration_limit")
_PHASE_COUPLED, _PHASE_DISTAL, _PHASE_DONE = 0, 1, 2
_R = {name: i for i, name in enumerate(STOP_REASONS)}


@dataclass(frozen=True)
class CloseHandConfig:
    """stop_distance [m]: a finger this close to the object has made contact;
    penetration_tolerance [m]: deepest allowed penetration of the closed hand (grid estimate);
    max_step [rad]: largest joint step; max_iterations: steps per finger; fine_margin [m]: a
    finger whose cluster bound is within this of ``stop_distance`` is swept sample by sample."""

    stop_distance: float = 0.0005
    penetration_tolerance: float = 0.001
    max_step: float = 0.5
    max_iterations: int = 80
    fine_margin: float = 0.004
    compiled: bool = True
    """Sweep with the compiled kernel (``planner.close_hand_kernel``, one finger at a time);
    False: the numpy lockstep sweep below, its reference."""


@dataclass(frozen=True)
class CloseHandResult:
    """q: B x 7 closed joints; stop_reason: B x 3 indices into STOP_REASONS per finger;
    penetration: B deepest penetration [m] of any hand sample after closing (>= 0);
    success: B, penetration within tolerance and no finger started in collision."""

    q: np.ndarray
    stop_reason: np.ndarray
    penetration: np.ndarray
    success: np.ndarray

    def reasons(self, i: int) -> tuple[str, ...]:
        return tuple(STOP_REASONS[r] for r in self.stop_reason[i])


def rotation_about(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """N x 4 x 4 rotations by ``angle`` (N) about unit axes (3, or N x 3)."""
    axis = np.broadcast_to(np.asarray(axis, dtype=float), (len(angle), 3))
    k = np.zeros((len(angle), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    out = np.tile(np.eye(4), (len(angle), 1, 1))
    out[:, :3, :3] = np.eye(3) + s * k + (1 - c) * (k @ k)
    return out


def _axis_distance(points: np.ndarray, X_JC: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Distance of child-frame points to the joint axis (through J's origin, along ``axis``)."""
    X_CJ = np.linalg.inv(X_JC)
    origin, direction = X_CJ[:3, 3], X_CJ[:3, :3] @ axis
    rel = points - origin
    return np.linalg.norm(rel - np.outer(rel @ direction, direction), axis=1)


def _pad(arrays: list[np.ndarray]) -> np.ndarray:
    """Stack per-finger arrays of possibly different lengths, repeating each one's first entry
    (a repeated sample changes no minimum)."""
    n = max(len(a) for a in arrays)
    return np.stack([np.concatenate([a, np.repeat(a[:1], n - len(a), axis=0)]) for a in arrays])


class _Fingers:
    """The three fingers' joints, samples, clusters and lever arms, stacked (finger first)."""

    def __init__(self, hand: PlannerHand) -> None:
        chains = hand.fingers
        self.knuckle = np.array([c.knuckle for c in chains])
        self.X_PJ = [np.stack([c.X_PJ[j] for c in chains]) for j in (0, 1)]
        self.axis = [np.stack([c.axis[j] for c in chains]) for j in (0, 1)]
        self.X_JC = [np.stack([c.X_JC[j] for c in chains]) for j in (0, 1)]
        self.coupling = np.asarray(hand.distal_coupling, dtype=float)
        prox, dist, r_p, r_d, r_dp = [], [], [], [], []
        cp, cd, rad_p, rad_d, lp, ld, ldp, mp, md = [], [], [], [], [], [], [], [], []
        for c in chains:
            pp, dp = hand.link_points(c.proximal), hand.link_points(c.distal)
            rp = _axis_distance(pp, c.X_JC[0], c.axis[0])
            rd = _axis_distance(dp, c.X_JC[1], c.axis[1])
            # Distal samples about the proximal axis: bounded by the distal joint's distance to
            # that axis plus their distance to the distal joint.
            joint_in_prox = (c.X_PJ[1] @ np.array([0, 0, 0, 1.0]))[:3]
            reach = np.linalg.norm(dp - np.linalg.inv(c.X_JC[1])[:3, 3], axis=1)
            rdp = _axis_distance(joint_in_prox[None], c.X_JC[0], c.axis[0])[0] + reach
            kp, kd = hand.clusters[c.proximal], hand.clusters[c.distal]
            prox.append(pp), dist.append(dp), r_p.append(rp), r_d.append(rd), r_dp.append(rdp)
            cp.append(kp.centres), cd.append(kd.centres)
            rad_p.append(kp.radius), rad_d.append(kd.radius)
            lp.append(kp.cluster_max(rp)), ld.append(kd.cluster_max(rd))
            ldp.append(kd.cluster_max(rdp))
            mp.append(kp.member), md.append(kd.member)
        self.prox_pts, self.dist_pts = _pad(prox), _pad(dist)
        self.r_prox, self.r_dist, self.r_dist_about_prox = _pad(r_p), _pad(r_d), _pad(r_dp)
        self.prox_centres, self.dist_centres = _pad(cp), _pad(cd)
        self.prox_radius, self.dist_radius = _pad(rad_p), _pad(rad_d)
        self.prox_lever, self.dist_lever, self.dist_lever_about_prox = _pad(lp), _pad(ld), \
            _pad(ldp)
        self.prox_member, self.dist_member = _pad(mp), _pad(md)

    def poses(self, X_OK: np.ndarray, k: np.ndarray, qp: np.ndarray, qd: np.ndarray):
        T_prox = (X_OK @ self.X_PJ[0][k] @ rotation_about(self.axis[0][k], qp)
                  @ self.X_JC[0][k])
        T_dist = T_prox @ self.X_PJ[1][k] @ rotation_about(self.axis[1][k], qd) @ self.X_JC[1][k]
        return T_prox, T_dist


def close_hand(hand: PlannerHand, sdf: ObjectSdf, X_OH: np.ndarray, q: np.ndarray,
               config: CloseHandConfig = CloseHandConfig(),
               obstacle_plane: np.ndarray | None = None) -> CloseHandResult:
    """Close all fingers of B grasps on the object; see the module docstring.

    obstacle_plane: ``(nx, ny, nz, offset)`` in O (n unit, ``n . p + offset >= 0`` free), e.g.
    the table: fingers stop on it as on the object (its distance is exact), and the reported
    penetration is the object's alone."""
    X_OH, q = check_grasps(X_OH, q)
    plane = None
    if obstacle_plane is not None:
        plane = np.asarray(obstacle_plane, dtype=float).reshape(-1)
        if plane.shape != (4,) or not np.all(np.isfinite(plane)) or \
                abs(np.linalg.norm(plane[:3]) - 1.0) > 1e-6:
            raise GraspInputError("obstacle_plane must be 4 finite numbers (nx, ny, nz, offset) "
                                  f"with a unit normal, got {obstacle_plane!r}.")
    q = np.clip(q, hand.q_lower, hand.q_upper)
    B = len(q)
    fingers = _Fingers(hand)
    link_poses = hand.link_poses(X_OH, q)
    X_OK = link_poses[:, fingers.knuckle].reshape(-1, 4, 4)  # row r = 3 * grasp + finger
    if config.compiled:
        reasons = _close_compiled(fingers, sdf, X_OK, q, hand, config, plane)
    else:
        phase = np.full(3 * B, _PHASE_COUPLED)
        reasons = np.full(3 * B, _R["iteration_limit"])
        for it in range(config.max_iterations):
            rows = np.flatnonzero(phase != _PHASE_DONE)
            if not len(rows):
                break
            _iterate(fingers, sdf, X_OK, q, rows, phase, reasons, hand, config, it == 0,
                     plane)
    reasons = reasons.reshape(B, 3)
    closed = sample_distances(hand, sdf, hand.link_poses(X_OH, q), 0.0)
    penetration = np.maximum(0.0, -closed.minimum.min(axis=1))
    started_in = np.any(reasons == _R["start_in_collision"], axis=1)
    success = (penetration <= config.penetration_tolerance) & ~started_in
    return CloseHandResult(q, reasons, penetration, success)


def _close_compiled(f: _Fingers, sdf: ObjectSdf, X_OK: np.ndarray, q: np.ndarray,
                    hand: PlannerHand, cfg: CloseHandConfig, plane: np.ndarray | None
                    ) -> np.ndarray:
    """The sweep of every finger row by the compiled kernel; writes q, returns the reasons."""
    B = len(q)
    k = np.tile(np.arange(3), B)
    b = np.repeat(np.arange(B), 3)
    grid = np.ascontiguousarray(np.asarray(sdf.values, dtype=float))
    qp, qd, reasons = close_hand_kernel.close_fingers(
        np.ascontiguousarray(X_OK), k, q[b, 1 + k].copy(), q[b, 4 + k].copy(),
        hand.q_upper[1:4].copy(), hand.q_upper[4:7].copy(), f.coupling, f.X_PJ[0],
        f.axis[0], f.X_JC[0], f.X_PJ[1], f.axis[1], f.X_JC[1], f.prox_centres, f.prox_radius,
        f.prox_lever, f.prox_member, f.prox_pts, f.r_prox, f.dist_centres, f.dist_radius,
        f.dist_lever, f.dist_lever_about_prox, f.dist_member, f.dist_pts, f.r_dist,
        f.r_dist_about_prox, grid, np.asarray(sdf.origin, dtype=float), float(sdf.spacing),
        np.zeros(4) if plane is None else plane, plane is not None,
        np.array([cfg.stop_distance, cfg.penetration_tolerance, cfg.max_step,
                  cfg.max_iterations, cfg.fine_margin]))
    q[b, 1 + k], q[b, 4 + k] = qp, qd
    return reasons


class _ObstacleField:
    """The object's grid distance, or the obstacle plane's where nearer (``distance`` only, as
    ``masked_distances`` needs)."""

    def __init__(self, sdf: ObjectSdf, plane: np.ndarray | None) -> None:
        self.sdf, self.plane = sdf, plane

    def distance(self, points: np.ndarray) -> np.ndarray:
        d = self.sdf.distance(points)
        if self.plane is not None:
            d = np.minimum(d, points @ self.plane[:3] + self.plane[3])
        return d


def _iterate(f: _Fingers, sdf: ObjectSdf, X_OK: np.ndarray, q: np.ndarray, rows: np.ndarray,
             phase: np.ndarray, reasons: np.ndarray, hand: PlannerHand, cfg: CloseHandConfig,
             first: bool, plane: np.ndarray | None = None) -> None:
    b, k = rows // 3, rows % 3
    ip, idd = 1 + k, 4 + k
    n = len(rows)
    T_prox, T_dist = f.poses(X_OK[rows], k, q[b, ip], q[b, idd])
    target = 0.5 * cfg.stop_distance
    # Coarse level: cluster bounds of both links; fine level: the samples of near clusters.
    field = _ObstacleField(sdf, plane)
    dc_p = field.distance(transform_points(T_prox, f.prox_centres[k]).reshape(-1, 3)).reshape(n,
                                                                                             -1)
    dc_d = field.distance(transform_points(T_dist, f.dist_centres[k]).reshape(-1, 3)).reshape(n,
                                                                                             -1)
    gap_p, gap_d = dc_p - f.prox_radius[k], dc_d - f.dist_radius[k]
    near_p = gap_p <= cfg.stop_distance + cfg.fine_margin
    near_d = gap_d <= cfg.stop_distance + cfg.fine_margin
    # Only fingers with a near cluster have samples to query.
    fine = np.flatnonzero(near_p.any(1) | near_d.any(1))
    kf, rf = k[fine], np.arange(len(fine))[:, None]
    d_prox = masked_distances(field, T_prox[fine], f.prox_pts[kf],
                              near_p[fine][rf, f.prox_member[kf]])
    d_dist = masked_distances(field, T_dist[fine], f.dist_pts[kf],
                              near_d[fine][rf, f.dist_member[kf]])
    d_prox_min, d_dist_min = np.full(n, np.inf), np.full(n, np.inf)
    if len(fine):
        d_prox_min[fine], d_dist_min[fine] = d_prox.min(1), d_dist.min(1)
    coupled = phase[rows] == _PHASE_COUPLED
    moving_min = np.where(coupled, np.minimum(d_prox_min, d_dist_min), d_dist_min)
    if first:
        stuck = moving_min < -cfg.penetration_tolerance
        phase[rows[stuck]] = _PHASE_DONE
        reasons[rows[stuck]] = _R["start_in_collision"]
    coupled &= phase[rows] != _PHASE_DONE
    touch_prox = coupled & (d_prox_min <= cfg.stop_distance)
    touch_dist = d_dist_min <= cfg.stop_distance
    done_distal = (phase[rows] != _PHASE_DONE) & touch_dist
    reasons[rows[done_distal & coupled]] = _R["distal_contact"]
    reasons[rows[done_distal & ~coupled]] = _R["breakaway_distal_contact"]
    phase[rows[done_distal]] = _PHASE_DONE
    phase[rows[touch_prox & ~done_distal]] = _PHASE_DISTAL

    # Advance: the largest conservative step, from the clusters or (near) from the samples.
    live = phase[rows] != _PHASE_DONE
    coupled = phase[rows] == _PHASE_COUPLED
    dist_room = q[b, idd] < hand.q_upper[idd]
    rate_d = np.where(coupled, f.coupling[k] * dist_room, 1.0)  # distal speed per step unit
    rate_p = coupled.astype(float)
    lever_dc = (rate_p[:, None] * f.dist_lever_about_prox[k]
                + rate_d[:, None] * f.dist_lever[k])
    # Clusters that were not near enter with their bound and largest lever arm, the samples of
    # near ones with their own distance and lever arm. Proximal samples only move while
    # coupled; samples on the axis (lever 0) never approach.
    far_p = np.where(near_p, np.inf, (gap_p - target) / np.maximum(f.prox_lever[k], 1e-9))
    far_d = np.where(near_d, np.inf, (gap_d - target) / np.maximum(lever_dc, 1e-9))
    step_p = np.where(coupled, far_p.min(1), np.inf)
    step_d = far_d.min(1)
    if len(fine):
        lever_d = (rate_p[fine, None] * f.r_dist_about_prox[kf]
                   + rate_d[fine, None] * f.r_dist[kf])
        sp = np.min((d_prox - target) / np.maximum(f.r_prox[kf], 1e-9), axis=1)
        step_p[fine] = np.where(coupled[fine], np.minimum(step_p[fine], sp), np.inf)
        sd = np.min((d_dist - target) / np.maximum(lever_d, 1e-9), axis=1)
        step_d[fine] = np.minimum(step_d[fine], sd)
    step = np.minimum(step_p, step_d)
    step = np.where(live, np.clip(step, 0.0, cfg.max_step), 0.0)
    q[b, ip] = np.minimum(q[b, ip] + rate_p * step, hand.q_upper[ip])
    q[b, idd] = np.minimum(q[b, idd] + rate_d * step, hand.q_upper[idd])
    at_prox_limit = live & coupled & (q[b, ip] >= hand.q_upper[ip])
    phase[rows[at_prox_limit]] = _PHASE_DISTAL
    reasons[rows[at_prox_limit]] = _R["joint_limit"]
    at_dist_limit = live & (q[b, idd] >= hand.q_upper[idd]) & ~coupled
    phase[rows[at_dist_limit]] = _PHASE_DONE
    proximal_touched = reasons[rows[at_dist_limit]] != _R["joint_limit"]
    reasons[rows[at_dist_limit][proximal_touched]] = _R["breakaway_distal_limit"]
