"""Close-hand (GraspIt!'s autoGrasp, kinematically) for many grasps at once.

Spread stays fixed. Each finger closes its proximal joint with the distal joint following at the
SDF's coupling ratio (the TorqueSwitch before breakaway) until a finger link touches the object
or the proximal joint reaches its limit. If the proximal link made the contact (or hit its
limit) the distal joint keeps closing alone (breakaway) until it touches or reaches its limit; a
contact on the distal link stops the finger. Motion uses conservative advancement: each step
turns the joints by the largest angle that moves no surface sample farther than its distance to
the object (per-sample lever arms about the joint axes), so samples never enter the object; the
finger stops once it is within ``stop_distance``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.hand import PlannerHand, check_grasps
from planner.sdf_grid import ObjectSdf

STOP_REASONS = ("distal_contact", "breakaway_distal_contact", "breakaway_distal_limit",
                "joint_limit", "start_in_collision", "iteration_limit")
_PHASE_COUPLED, _PHASE_DISTAL, _PHASE_DONE = 0, 1, 2


@dataclass(frozen=True)
class CloseHandConfig:
    """stop_distance [m]: a finger this close to the object has made contact;
    penetration_tolerance [m]: deepest allowed penetration of the closed hand (grid estimate);
    max_step [rad]: largest joint step; max_iterations: steps per finger; sample_spacing [m]:
    spacing of the finger-link samples that drive the sweep."""

    stop_distance: float = 0.0005
    penetration_tolerance: float = 0.001
    max_step: float = 0.2
    max_iterations: int = 80
    sample_spacing: float = 0.004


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
    """N x 4 x 4 rotations by ``angle`` (N) about the unit ``axis`` (3,)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    out = np.tile(np.eye(4), (len(angle), 1, 1))
    out[:, :3, :3] = np.eye(3) + s * k + (1 - c) * (k @ k)
    return out


class _Finger:
    """Samples and lever arms of one finger's proximal and distal links."""

    def __init__(self, hand: PlannerHand, k: int, spacing: float) -> None:
        chain = hand.fingers[k]
        self.chain = chain
        self.prox_pts = hand.link_samples(chain.proximal, spacing)
        self.dist_pts = hand.link_samples(chain.distal, spacing)
        self.coupling = hand.distal_coupling[k]
        self.q_index = (1 + k, 4 + k)
        # Lever arm of each sample about the proximal axis (prox samples), and about the distal
        # axis (distal samples); distal samples about the proximal axis are bounded by the
        # distal joint's distance to that axis plus their distance to the distal joint.
        self.r_prox = _axis_distance(self.prox_pts, chain.X_JC[0], chain.axis[0])
        self.r_dist = _axis_distance(self.dist_pts, chain.X_JC[1], chain.axis[1])
        joint_in_prox = (chain.X_PJ[1] @ np.array([0, 0, 0, 1.0]))[:3]
        reach = np.linalg.norm(self.dist_pts - (np.linalg.inv(chain.X_JC[1])[:3, 3]), axis=1)
        self.r_dist_about_prox = _axis_distance(joint_in_prox[None], chain.X_JC[0],
                                                chain.axis[0])[0] + reach

    def poses(self, X_OK: np.ndarray, qp: np.ndarray, qd: np.ndarray):
        c = self.chain
        T_prox = X_OK @ c.X_PJ[0] @ rotation_about(c.axis[0], qp) @ c.X_JC[0]
        T_dist = T_prox @ c.X_PJ[1] @ rotation_about(c.axis[1], qd) @ c.X_JC[1]
        return T_prox, T_dist


def _axis_distance(points: np.ndarray, X_JC: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Distance of child-frame points to the joint axis (through J's origin, along ``axis``)."""
    X_CJ = np.linalg.inv(X_JC)
    origin, direction = X_CJ[:3, 3], X_CJ[:3, :3] @ axis
    rel = points - origin
    return np.linalg.norm(rel - np.outer(rel @ direction, direction), axis=1)


def _transform(T: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return np.matmul(pts, T[:, :3, :3].transpose(0, 2, 1)) + T[:, None, :3, 3]


def close_hand(hand: PlannerHand, sdf: ObjectSdf, X_OH: np.ndarray, q: np.ndarray,
               config: CloseHandConfig = CloseHandConfig()) -> CloseHandResult:
    """Close all fingers of B grasps on the object; see the module docstring."""
    X_OH, q = check_grasps(X_OH, q)
    q = np.clip(q, hand.q_lower, hand.q_upper)
    B = len(q)
    link_poses = hand.link_poses(X_OH, q)
    reasons = np.full((B, 3), STOP_REASONS.index("iteration_limit"))
    for k in range(3):
        finger = _Finger(hand, k, config.sample_spacing)
        X_OK = link_poses[:, finger.chain.knuckle]
        _close_finger(finger, sdf, X_OK, q, reasons[:, k], hand, config)
    final = hand.surface_points(hand.link_poses(X_OH, q))
    penetration = np.maximum(0.0, -sdf.distance(final.reshape(-1, 3)).reshape(B, -1).min(axis=1))
    started_in = np.any(reasons == STOP_REASONS.index("start_in_collision"), axis=1)
    success = (penetration <= config.penetration_tolerance) & ~started_in
    return CloseHandResult(q, reasons, penetration, success)


def _close_finger(finger: _Finger, sdf: ObjectSdf, X_OK: np.ndarray, q: np.ndarray,
                  reasons: np.ndarray, hand: PlannerHand, cfg: CloseHandConfig) -> None:
    ip, idd = finger.q_index
    phase = np.full(len(q), _PHASE_COUPLED)
    target = 0.5 * cfg.stop_distance
    for it in range(cfg.max_iterations):
        rows = np.flatnonzero(phase != _PHASE_DONE)
        if not len(rows):
            return
        T_prox, T_dist = finger.poses(X_OK[rows], q[rows, ip], q[rows, idd])
        d_prox = sdf.distance(_transform(T_prox, finger.prox_pts).reshape(-1, 3)).reshape(
            len(rows), -1)
        d_dist = sdf.distance(_transform(T_dist, finger.dist_pts).reshape(-1, 3)).reshape(
            len(rows), -1)
        coupled = phase[rows] == _PHASE_COUPLED
        moving_min = np.where(coupled, np.minimum(d_prox.min(1), d_dist.min(1)), d_dist.min(1))
        if it == 0:
            stuck = moving_min < -cfg.penetration_tolerance
            phase[rows[stuck]] = _PHASE_DONE
            reasons[rows[stuck]] = STOP_REASONS.index("start_in_collision")
        coupled &= phase[rows] != _PHASE_DONE
        touch_prox = coupled & (d_prox.min(1) <= cfg.stop_distance)
        touch_dist = d_dist.min(1) <= cfg.stop_distance
        done_distal = (phase[rows] != _PHASE_DONE) & touch_dist
        reasons[rows[done_distal & coupled]] = STOP_REASONS.index("distal_contact")
        reasons[rows[done_distal & ~coupled]] = STOP_REASONS.index("breakaway_distal_contact")
        phase[rows[done_distal]] = _PHASE_DONE
        phase[rows[touch_prox & ~done_distal]] = _PHASE_DISTAL
        _advance(finger, rows, phase, q, d_prox, d_dist, target, hand, reasons, cfg)


def _advance(finger: _Finger, rows: np.ndarray, phase: np.ndarray, q: np.ndarray,
             d_prox: np.ndarray, d_dist: np.ndarray, target: float, hand: PlannerHand,
             reasons: np.ndarray, cfg: CloseHandConfig) -> None:
    ip, idd = finger.q_index
    live = phase[rows] != _PHASE_DONE
    coupled = phase[rows] == _PHASE_COUPLED
    dist_room = q[rows, idd] < hand.q_upper[idd]
    rate_d = np.where(coupled, finger.coupling * dist_room, 1.0)  # distal speed per step unit
    rate_p = coupled.astype(float)
    lever_d = rate_p[:, None] * finger.r_dist_about_prox[None] + rate_d[:, None] * finger.r_dist
    # Proximal samples only move while coupled; samples on the axis (lever 0) never approach.
    step_p = np.where(coupled, np.min((d_prox - target) / np.maximum(finger.r_prox, 1e-9)[None],
                                      axis=1), np.inf)
    step_d = np.min((d_dist - target) / np.maximum(lever_d, 1e-9), axis=1)
    step = np.clip(np.minimum(step_p, step_d), 0.0, cfg.max_step)
    step = np.where(live, step, 0.0)
    q[rows, ip] = np.minimum(q[rows, ip] + rate_p * step, hand.q_upper[ip])
    q[rows, idd] = np.minimum(q[rows, idd] + rate_d * step, hand.q_upper[idd])
    at_prox_limit = live & coupled & (q[rows, ip] >= hand.q_upper[ip])
    phase[rows[at_prox_limit]] = _PHASE_DISTAL
    reasons[rows[at_prox_limit]] = STOP_REASONS.index("joint_limit")
    at_dist_limit = live & (q[rows, idd] >= hand.q_upper[idd]) & ~coupled
    phase[rows[at_dist_limit]] = _PHASE_DONE
    proximal_touched = reasons[rows[at_dist_limit]] != STOP_REASONS.index("joint_limit")
    reasons[rows[at_dist_limit][proximal_touched]] = STOP_REASONS.index("breakaway_distal_limit")
