"""The parameter-free finger refinement layer: each finger's proximal joint sweeps closed until
the finger is within ``offset`` of the object, then its distal joint does the same.

The sweep runs on a subsample of each finger's proximal and distal link surface
(``RefinementConfig.points_per_link``) through the project's Barrett kinematics layer: the
knuckle poses come from the layer once per hand, and each sweep step composes only the finger's
two moving joints (the layer's own joint tables), coarse steps first and then fine steps inside
the bracket where contact begins. The chosen joint angles carry no gradient (a first contact is
a discrete choice); what the refined hand's surface owes to the hand pose and the spread flows
back through the kinematics when the caller poses the hand with the refined joints. The same
layer runs at inference."""

from __future__ import annotations

import math

import torch
from torch import nn

from models.kinematics import BarrettKinematics
from models.multifingan.config import RefinementConfig
from models.multifingan.volumes import SdfVolumes

__all__ = ["FingerRefinement"]


class FingerRefinement(nn.Module):
    def __init__(self, kinematics: BarrettKinematics, config: RefinementConfig) -> None:
        super().__init__()
        self.kinematics, self.config = kinematics, config
        names = kinematics.link_names
        child = list(kinematics._child)
        self._knuckle, self._joints = [], []
        self._local: list[torch.Tensor] = []
        for links in kinematics.config.finger_links:
            knuckle, proximal, distal = (names.index(n) for n in links)
            self._knuckle.append(knuckle)
            self._joints.append((child.index(proximal), child.index(distal)))
            parts = []
            for part in ("proximal", "distal"):
                idx = torch.nonzero(kinematics.point_link_index ==
                                    (proximal if part == "proximal" else distal)).view(-1)
                stride = max(1, len(idx) // config.points_per_link)
                parts.append(kinematics.points_link[idx[::stride][:config.points_per_link]])
            self._local.append(parts)
        self._coarse_p, self._fine_p = _split(config.proximal_steps)
        self._coarse_d, self._fine_d = _split(config.distal_steps)

    def _joint(self, j: int, values: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """X_PC of SDF joint j at angles ``values`` (n): rotation n x 3 x 3, offset n x 3."""
        k = self.kinematics
        K = k.joint_K[j].to(values.dtype)
        K2 = k.joint_K2[j].to(values.dtype)
        X_PJ, X_JC = k.joint_X_PJ[j].to(values.dtype), k.joint_X_JC[j].to(values.dtype)
        s, c = torch.sin(values)[:, None, None], torch.cos(values)[:, None, None]
        R_q = torch.eye(3, dtype=values.dtype) + s * K + (1.0 - c) * K2
        R = X_PJ[:3, :3] @ R_q @ X_JC[:3, :3]
        t = (X_PJ[:3, :3] @ (R_q @ X_JC[:3, 3:])).squeeze(-1) + X_PJ[:3, 3]
        return R, t

    def _gaps(self, finger: int, R_K, t_K, proximal, distal, volumes, index, X_OF,
              distal_only: bool) -> torch.Tensor:
        """Smallest signed distance (n) of one finger's samples at the given joint angles (n);
        R_K, t_K: the finger's knuckle pose (n) in the hand's frame F."""
        jp, jd = self._joints[finger]
        Rp, tp = self._joint(jp, proximal)
        R1, t1 = R_K @ Rp, (R_K @ tp[..., None]).squeeze(-1) + t_K
        Rd, td = self._joint(jd, distal)
        R2, t2 = R1 @ Rd, (R1 @ td[..., None]).squeeze(-1) + t1
        local_p, local_d = (x.to(proximal.dtype) for x in self._local[finger])
        points = [torch.einsum("nij,sj->nsi", R2, local_d) + t2[:, None]]
        if not distal_only:
            points.append(torch.einsum("nij,sj->nsi", R1, local_p) + t1[:, None])
        points = torch.cat(points, dim=1)
        if X_OF is not None:
            points = points @ X_OF[:, :3, :3].transpose(1, 2) + X_OF[:, None, :3, 3]
        return volumes.distance(points, index).amin(dim=1)

    def _sweep(self, poses, lo: torch.Tensor, hi: torch.Tensor, fixed: torch.Tensor,
               distal: bool, coarse: int, fine: int, volumes, index, X_OF) -> torch.Tensor:
        """Per hand and finger (B x 3) the first angle in [lo, hi] within ``offset``: ``coarse``
        steps, then ``fine`` steps between the last clear coarse step and the first touching
        one; ``hi`` where none touches, ``lo`` where the start already does."""
        B = lo.shape[0]
        out = torch.empty_like(lo)
        for f in range(3):
            R_K = poses[:, self._knuckle[f], :3, :3]
            t_K = poses[:, self._knuckle[f], :3, 3]
            a, b = lo[:, f], hi[:, f]
            for steps, refine in ((coarse, False), (fine, True)):
                fractions = torch.linspace(0.0, 1.0, steps, dtype=lo.dtype)
                angles = a[:, None] + fractions[None] * (b - a)[:, None]  # B x steps
                flat = angles.reshape(-1)
                other = _repeat(fixed[:, f], steps)
                gaps = self._gaps(f, _repeat(R_K, steps), _repeat(t_K, steps),
                                  other if distal else flat, flat if distal else other,
                                  volumes, _repeat(index, steps), _repeat(X_OF, steps),
                                  distal).view(B, steps)
                touching = gaps < self.config.offset
                any_touch = touching.any(1)
                first = torch.where(any_touch, touching.float().argmax(1),
                                    torch.full((B,), steps - 1))
                if not refine:
                    start_touch = any_touch & (first == 0)
                    prev = torch.clamp(first - 1, min=0)
                    a_new = torch.gather(angles, 1, prev[:, None]).squeeze(1)
                    b_new = torch.gather(angles, 1, first[:, None]).squeeze(1)
                    done_hi = ~any_touch
                    a, b = a_new, b_new
                else:
                    chosen = torch.gather(angles, 1, first[:, None]).squeeze(1)
                    chosen = torch.where(any_touch, chosen, b)
            out[:, f] = torch.where(start_touch, lo[:, f],
                                    torch.where(done_hi, hi[:, f], chosen))
        return out

    def forward(self, q: torch.Tensor, R: torch.Tensor, T: torch.Tensor, volumes: SdfVolumes,
                index: torch.Tensor | None = None, X_OF: torch.Tensor | None = None
                ) -> torch.Tensor:
        """Refined joints (B x 7): q's spread (with its gradient), proximal and distal joints
        closed onto the object from open. R: B x 3 x 3 and T: B x 3, the hand in frame F;
        X_OF: B x 4 x 4 from F to the volumes' object frames (None: F is O); index: volume per
        row (None: row b uses volume b, or volume 0 when there is one)."""
        with torch.no_grad():
            qd = q.detach()
            zeros = torch.zeros_like(qd[:, 1:4])
            poses = self.kinematics.link_poses(torch.cat([qd[:, :1], zeros, zeros], 1),
                                               T.detach(), R.detach())
            cfg = self.config
            full_p = torch.full_like(zeros, cfg.proximal_max)
            proximal = self._sweep(poses, zeros, full_p, zeros, False, self._coarse_p,
                                   self._fine_p, volumes, index, X_OF)
            full_d = torch.full_like(zeros, cfg.distal_max)
            distal = self._sweep(poses, zeros, full_d, proximal, True, self._coarse_d,
                                 self._fine_d, volumes, index, X_OF)
        return torch.cat([q[:, :1], proximal, distal], dim=1)


def _repeat(x: torch.Tensor | None, n: int) -> torch.Tensor | None:
    """Each row n times in a row (None stays None)."""
    return None if x is None else x.repeat_interleave(n, 0)


def _split(steps: int) -> tuple[int, int]:
    """A sweep of ``steps`` equal steps as coarse x fine: about sqrt(steps) coarse steps, and
    fine steps that reach the same resolution inside one coarse interval."""
    coarse = max(2, int(round(math.sqrt(steps))) + 1)
    fine = max(2, int(math.ceil((steps - 1) / (coarse - 1))) + 1)
    return coarse, fine
