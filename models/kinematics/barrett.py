"""Differentiable, batched forward kinematics of the Barrett BH8-282 hand, built from its SDF.

Joint-limit policy: ``forward`` uses q exactly as given (no clamping, so gradients reach every
joint and values outside the limits give the kinematics of the extrapolated angles, as Drake's
``SetPositions`` would). Limits come from the SDF (``q_lower``/``q_upper``; the spread's range is
also intersected with the range its mimicking joint bh_j21 allows). Use ``limit_violation(q)``
(a differentiable squared-excess penalty, zero inside the limits) as a loss term,
``clamp_to_limits(q)`` to project, ``within_limits(q)`` to test; or set
``HandKinematicsConfig(clamp_joints=True)`` to clamp inside ``forward``.

The layer has no trainable parameters; its buffers are non-persistent (not in ``state_dict``).

Buffers are float64 after ``from_sdf``; ``.to(device)`` moves them, and ``forward`` casts them to
the inputs' dtype, so results follow the inputs' dtype and device. ``points``/``normals`` are
B×P×3 transposed views of B×3×P storage (one GEMM for all points); ``.contiguous()`` if needed.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import torch
from torch import nn

from models.errors import HandModelError
from models.kinematics import tables as tb
from models.kinematics.config import FINGER_PARTS, HandKinematicsConfig, HandKinematicsResult
from models.kinematics.inputs import check_inputs, check_joint_batch
from models.kinematics.rotations import axis_angle_to_matrix
from models.kinematics.sdf_model import HandModelSpec
from models.kinematics.sdf_tree import load_hand_model

_LOG = logging.getLogger(__name__)


def default_sdf_path() -> Path:
    """repo_root/sdf/barrett/bh282.sdf, located relative to this file."""
    return Path(__file__).resolve().parents[2] / "sdf" / "barrett" / "bh282.sdf"


def _homogeneous(R: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    bottom = torch.zeros(*R.shape[:-2], 1, 4, dtype=R.dtype, device=R.device)
    bottom[..., 0, 3] = 1.0
    return torch.cat((torch.cat((R, t[..., None]), -1), bottom), -2)


def _block_tables(surface: tb.SurfaceTables, num_links: int) -> dict[str, np.ndarray]:
    """Block-diagonal link-frame points (4L × P, homogeneous) and normals (3L × P)."""
    num = surface.points.shape[0]
    points, normals = np.zeros((num_links, 4, num)), np.zeros((num_links, 3, num))
    for link, start, end in surface.slices:
        points[link, :3, start:end] = surface.points[start:end].T
        points[link, 3, start:end] = 1.0
        normals[link, :, start:end] = surface.normals[start:end].T
    return {"points_block": points.reshape(num_links * 4, num),
            "normals_block": normals.reshape(num_links * 3, num)}


class BarrettKinematics(nn.Module):
    """q (B×7 [rad], the grasp order) and X_OH (translation B×3 [m], rotation B×3 axis-angle
    [rad] or B×3×3) -> every link's pose, tip frames, surface samples and approach axis in O."""

    def __init__(self, spec: HandModelSpec, config: HandKinematicsConfig) -> None:
        super().__init__()
        self.spec, self.config = spec, config
        joints = tb.joint_tables(spec, config)
        X_HB = tb.hand_frame_offset(spec, config)
        surface = tb.surface_tables(spec, config, X_HB)
        lower, upper = tb.q_limits(spec, joints, tuple(config.q_joints))
        mult, off = tb.distal_coupling(spec, tuple(config.q_joints))
        self.link_names: tuple[str, ...] = spec.links
        self.joint_names: tuple[str, ...] = joints.names
        self.q_joint_names: tuple[str, ...] = tuple(config.q_joints)
        self.tip_names: tuple[str, ...] = tuple(config.tip_frames)
        self._parent, self._child, self._root = joints.parent, joints.child, spec.links.index(
            spec.root)
        self.distal_multiplier = tuple(float(m) for m in mult)
        self.distal_offset = tuple(float(o) for o in off)
        tips = [spec.frame(n) for n in self.tip_names]
        self._tip_link = tuple(spec.links.index(f.link) for f in tips)
        f64 = {
            "X_HB": X_HB, "joint_X_PJ": joints.X_PJ, "joint_X_JC": joints.X_JC,
            "joint_K": joints.K, "joint_K2": joints.K @ joints.K, "coupling": joints.coupling,
            "coupling_offset": joints.offset, "q_lower": lower, "q_upper": upper,
            "distal_mult": mult, "distal_off": off,
            "tip_X_LF": np.stack([f.X_LF for f in tips]) if tips else np.zeros((0, 4, 4)),
            "points_link": surface.points, "normals_link": surface.normals,
            "point_area": surface.area, **_block_tables(surface, len(spec.links))}
        # Non-persistent: the SDF, not a checkpoint, is the source of these constants.
        for name, value in f64.items():
            self.register_buffer(name, torch.as_tensor(np.asarray(value), dtype=torch.float64),
                                 persistent=False)
        for name, value in (("point_link_index", surface.link_index.astype(np.int64)),
                            ("palm_mask", surface.palm_mask), ("pad_mask", surface.pad_mask)):
            self.register_buffer(name, torch.as_tensor(value), persistent=False)
        _LOG.debug("BarrettKinematics: %d links, %d joints, %d surface points",
                   len(self.link_names), len(self.joint_names), self.num_points)

    @classmethod
    def from_sdf(cls, path: str | Path | None = None,
                 config: HandKinematicsConfig | None = None) -> BarrettKinematics:
        """Parse ``path`` (default :func:`default_sdf_path`) and build the layer with ``config``
        (default ``HandKinematicsConfig()``)."""
        spec = load_hand_model(Path(path) if path is not None else default_sdf_path())
        return cls(spec, config if config is not None else HandKinematicsConfig())

    @property
    def num_points(self) -> int:
        return int(self.points_link.shape[0])

    def _buf(self, name: str, like: torch.Tensor) -> torch.Tensor:
        return getattr(self, name).to(dtype=like.dtype, device=like.device)

    def link_point_mask(self, link: str) -> torch.Tensor:
        """P booleans selecting the surface points of ``link``."""
        if link not in self.link_names:
            raise HandModelError(f"unknown link {link!r}; links: {list(self.link_names)}")
        return self.point_link_index == self.link_names.index(link)

    def finger_point_mask(self, finger: int, part: str) -> torch.Tensor:
        """P booleans of finger 1..3's ``part`` in ('knuckle', 'proximal', 'distal')."""
        if finger not in (1, 2, 3) or part not in FINGER_PARTS:
            raise HandModelError(f"finger must be 1..3 and part one of {FINGER_PARTS}, "
                                 f"got {finger!r}, {part!r}")
        return self.link_point_mask(self.config.finger_links[finger - 1][FINGER_PARTS.index(part)])

    def coupled_joints(self, spread: torch.Tensor, proximal: torch.Tensor) -> torch.Tensor:
        """q (B×7) with distal = multiplier * proximal + offset from the SDF's drake:mimic.

        spread: B or B×1 [rad]; proximal: B×3 [rad]."""
        spread = spread[:, None] if spread.dim() == 1 else spread
        check_joint_batch("spread", spread, 1)
        check_joint_batch("proximal", proximal, 3)
        distal = proximal * self._buf("distal_mult", proximal) + self._buf("distal_off", proximal)
        return torch.cat((spread, proximal, distal), -1)

    def clamp_to_limits(self, q: torch.Tensor) -> torch.Tensor:
        """q clamped into [q_lower, q_upper] (gradient 1 inside, 0 where clamped)."""
        return torch.clamp(q, self._buf("q_lower", q), self._buf("q_upper", q))

    def limit_violation(self, q: torch.Tensor) -> torch.Tensor:
        """Per grasp (B) sum of squared excess beyond the limits [rad^2]; differentiable."""
        low = torch.relu(self._buf("q_lower", q) - q)
        high = torch.relu(q - self._buf("q_upper", q))
        return (low * low + high * high).sum(-1)

    def within_limits(self, q: torch.Tensor, tolerance: float = 1e-9) -> torch.Tensor:
        """B booleans: every joint within [lower - tolerance, upper + tolerance] [rad]."""
        return ((q >= self._buf("q_lower", q) - tolerance)
                & (q <= self._buf("q_upper", q) + tolerance)).all(-1)

    def _joint_transforms(self, q: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """Values (B×J) of all SDF joints and their X_PC(q) as rotations B×J×3×3, offsets B×J×3."""
        values = q @ self._buf("coupling", q).T + self._buf("coupling_offset", q)
        s, c = torch.sin(values)[..., None, None], torch.cos(values)[..., None, None]
        eye = torch.eye(3, dtype=q.dtype, device=q.device)
        R_q = eye + s * self._buf("joint_K", q) + (1.0 - c) * self._buf("joint_K2", q)
        X_PJ, X_JC = self._buf("joint_X_PJ", q), self._buf("joint_X_JC", q)
        R_PJ = X_PJ[:, :3, :3]
        R_PC = R_PJ @ R_q @ X_JC[:, :3, :3]
        t_PC = (R_PJ @ (R_q @ X_JC[:, :3, 3:])).squeeze(-1) + X_PJ[:, :3, 3]
        return values, R_PC, t_PC

    def _link_poses(self, q: torch.Tensor, R_OH: torch.Tensor,
                    p_OH: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(R_OL B×L×3×3, p_OL B×L×3, joint values B×J), composed down the tree."""
        values, R_PC, t_PC = self._joint_transforms(q)
        X_HB = self._buf("X_HB", q)
        R: list[torch.Tensor | None] = [None] * len(self.link_names)
        t: list[torch.Tensor | None] = [None] * len(self.link_names)
        R[self._root] = R_OH @ X_HB[:3, :3]
        t[self._root] = R_OH @ X_HB[:3, 3] + p_OH
        for j, (parent, child) in enumerate(zip(self._parent, self._child, strict=True)):
            R[child] = R[parent] @ R_PC[:, j]
            t[child] = (R[parent] @ t_PC[:, j, :, None]).squeeze(-1) + t[parent]
        return torch.stack(R, 1), torch.stack(t, 1), values

    def _surface(self, link_poses: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """All points in one GEMM: [X_OL rows of every link] (3B × 4L) @ block-diagonal
        homogeneous link-frame points (4L × P) -> 3B × P; normals likewise without translation."""
        batch, links = link_poses.shape[:2]
        M = link_poses[:, :, :3, :].permute(0, 2, 1, 3)  # B×3×L×4
        points = M.reshape(batch * 3, links * 4) @ self._buf("points_block", link_poses)
        normals = M[..., :3].reshape(batch * 3, links * 3) @ self._buf("normals_block", link_poses)
        shape = (batch, 3, points.shape[-1])
        return points.view(shape).transpose(1, 2), normals.view(shape).transpose(1, 2)

    def link_poses(self, q: torch.Tensor, translation: torch.Tensor,
                   rotation: torch.Tensor) -> torch.Tensor:
        """Only the link poses X_OL (B×L×4×4, order ``link_names``) of ``forward``, without the
        surface samples (much cheaper when only poses are needed)."""
        check_inputs(q, translation, rotation, self.config.check_inputs)
        if self.config.clamp_joints:
            q = self.clamp_to_limits(q)
        R_OH = axis_angle_to_matrix(rotation) if rotation.dim() == 2 else rotation
        R_OL, p_OL, _ = self._link_poses(q, R_OH, translation)
        return _homogeneous(R_OL, p_OL)

    def forward(self, q: torch.Tensor, translation: torch.Tensor,
                rotation: torch.Tensor) -> HandKinematicsResult:
        """Kinematics of B grasps: q B×7 [rad], translation B×3 [m] (p_OH), rotation B×3
        axis-angle [rad] or B×3×3 (R_OH, used as given: not re-orthonormalised)."""
        check_inputs(q, translation, rotation, self.config.check_inputs)
        if self.config.clamp_joints:
            q = self.clamp_to_limits(q)
        R_OH = axis_angle_to_matrix(rotation) if rotation.dim() == 2 else rotation
        R_OL, p_OL, joint_values = self._link_poses(q, R_OH, translation)
        link_poses = _homogeneous(R_OL, p_OL)
        tips, X_LT = list(self._tip_link), self._buf("tip_X_LF", q)
        R_OT = R_OL[:, tips] @ X_LT[:, :3, :3]
        p_OT = (R_OL[:, tips] @ X_LT[:, :3, 3:]).squeeze(-1) + p_OL[:, tips]
        tip_poses = _homogeneous(R_OT, p_OT)
        points, normals = self._surface(link_poses)
        return HandKinematicsResult(
            link_names=self.link_names, link_poses=link_poses, tip_names=self.tip_names,
            tip_poses=tip_poses, tip_positions=p_OT, hand_pose=_homogeneous(R_OH, translation),
            approach_axis=R_OH[..., 2], points=points, normals=normals,
            point_area=self._buf("point_area", q),
            point_link_index=self.point_link_index.to(q.device),
            palm_mask=self.palm_mask.to(q.device), pad_mask=self.pad_mask.to(q.device),
            joint_names=self.joint_names,
            joint_positions=joint_values)
