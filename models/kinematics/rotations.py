"""Differentiable rotation conversions in torch (axis-angle <-> rotation matrix).

Axis-angle vectors ``v`` [rad] encode a rotation of angle ``|v|`` about ``v/|v|``. Both functions
accept any leading batch shape (``...×3`` and ``...×3×3``), keep dtype and device, and are safe
at and near the zero angle: the ill-conditioned ratios use Taylor expansions there, so values and
gradients are finite everywhere.
"""

from __future__ import annotations

import torch

# Below this squared angle [rad^2] sin(x)/x uses its Taylor series (truncation error < 1e-20).
_SMALL_ANGLE_SQ = 1e-4


def _sinc(x_sq: torch.Tensor) -> torch.Tensor:
    """sin(x)/x as a function of x^2, smooth at 0."""
    small = x_sq < _SMALL_ANGLE_SQ
    safe_sq = torch.where(small, torch.ones_like(x_sq), x_sq)
    x = torch.sqrt(safe_sq)
    taylor = 1.0 - x_sq / 6.0 + x_sq * x_sq / 120.0 - x_sq * x_sq * x_sq / 5040.0
    return torch.where(small, taylor, torch.sin(x) / x)


def skew(v: torch.Tensor) -> torch.Tensor:
    """The cross-product matrix [v]_x (``...×3`` -> ``...×3×3``)."""
    x, y, z = v.unbind(-1)
    o = torch.zeros_like(x)
    rows = (torch.stack((o, -z, y), -1), torch.stack((z, o, -x), -1), torch.stack((-y, x, o), -1))
    return torch.stack(rows, -2)


def axis_angle_to_matrix(axis_angle: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (``...×3×3``) from axis-angle vectors (``...×3``) [rad].

    Rodrigues' formula R = I + a K + b K^2 with K = [v]_x, a = sin(t)/t and
    b = (1 - cos t)/t^2 = a(t/2)^2 / 2, both evaluated stably near t = 0.
    """
    theta_sq = (axis_angle * axis_angle).sum(-1)
    a = _sinc(theta_sq)
    half = _sinc(theta_sq / 4.0)
    b = 0.5 * half * half
    k = skew(axis_angle)
    eye = torch.eye(3, dtype=axis_angle.dtype, device=axis_angle.device)
    return eye + a[..., None, None] * k + b[..., None, None] * (k @ k)


def _matrix_to_quaternion(m: torch.Tensor) -> torch.Tensor:
    """Unit quaternions (w, x, y, z) with w >= 0 from rotation matrices (Shepperd's method)."""
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    trace_terms = torch.stack((1 + m00 + m11 + m22, 1 + m00 - m11 - m22,
                               1 - m00 + m11 - m22, 1 - m00 - m11 + m22), -1)
    m21, m12, m02, m20, m10, m01 = (m[..., 2, 1], m[..., 1, 2], m[..., 0, 2], m[..., 2, 0],
                                    m[..., 1, 0], m[..., 0, 1])
    d21, d02, d10 = m21 - m12, m02 - m20, m10 - m01
    s21, s02, s10 = m21 + m12, m02 + m20, m10 + m01
    # Candidate (unnormalised) quaternions, each scaled by 4*q_i for its pivot component i.
    cands = torch.stack((
        torch.stack((trace_terms[..., 0], d21, d02, d10), -1),
        torch.stack((d21, trace_terms[..., 1], s10, s02), -1),
        torch.stack((d02, s10, trace_terms[..., 2], s21), -1),
        torch.stack((d10, s02, s21, trace_terms[..., 3]), -1),
    ), -2)
    best = trace_terms.argmax(-1)
    idx = best[..., None, None].expand(*best.shape, 1, 4)
    quat = torch.gather(cands, -2, idx).squeeze(-2)
    quat = quat / torch.linalg.vector_norm(quat, dim=-1, keepdim=True)
    return torch.where(quat[..., :1] < 0, -quat, quat)


def matrix_to_axis_angle(matrix: torch.Tensor) -> torch.Tensor:
    """Axis-angle vectors (``...×3``, angle in [0, pi]) from rotation matrices (``...×3×3``).

    Inverse of :func:`axis_angle_to_matrix` for angles below pi; at exactly pi the sign of the
    axis is arbitrary.
    """
    quat = _matrix_to_quaternion(matrix)
    w, vec = quat[..., 0], quat[..., 1:]
    n_sq = (vec * vec).sum(-1)
    n = torch.sqrt(torch.where(n_sq > 0, n_sq, torch.ones_like(n_sq)))
    half_angle = torch.atan2(n, w)
    # angle / |vec| = 2 atan2(n, w) / n ; near n = 0 (w ~ 1): 2/w (1 - n^2/(3 w^2)).
    small = n_sq < _SMALL_ANGLE_SQ
    w_safe = torch.where(small, w, torch.ones_like(w))
    ratio_small = 2.0 / w_safe * (1.0 - n_sq / (3.0 * w_safe * w_safe))
    ratio = torch.where(small, ratio_small, 2.0 * half_angle / n)
    return vec * ratio[..., None]
