"""The parameter-free finger refinement layer: each finger's proximal joint sweeps closed until
the finger is within ``offset`` of the object, then its distal joint does the same.

The sweep runs on a subsample of each finger's proximal and distal link surface
(``RefinementConfig.points_per_link``) through the project's Barrett kinematics layer: the
knuckle poses come from the layer once per hand, and each sweep step composes only the finger's
two moving joints (the layer's own joint tables), coarse steps first and then fine steps inside
the bracket where contact begins. The chosen joint angles carry no gradient (a first contact is
a discrete choice); what the refined hand's surface owes to the hand pose and the spread flows
back through the kinematics when the caller poses the hand with the refined joints. The same
layer runs at inference, where the sweeps may run on chunks of rows with a ``should_stop``
callable read between them (each row's joints are its own: the same bit for bit, tested)."""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
from torch import nn

from models.errors import ModelsStopped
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
        self._knuckle, joints_p, joints_d, local_p, local_d = [], [], [], [], []
        for links in kinematics.config.finger_links:
            knuckle, proximal, distal = (names.index(n) for n in links)
            self._knuckle.append(knuckle)
            joints_p.append(child.index(proximal))
            joints_d.append(child.index(distal))
            for link, out in ((proximal, local_p), (distal, local_d)):
                idx = torch.nonzero(kinematics.point_link_index == link).view(-1)
                stride = max(1, len(idx) // config.points_per_link)
                out.append(kinematics.points_link[idx[::stride][:config.points_per_link]])
        n_p, n_d = min(len(x) for x in local_p), min(len(x) for x in local_d)
        # Per finger (3 x ...): the moving joints' tables and the sampled link points.
        self._tables = self._stack_tables(kinematics, joints_p, joints_d)
        self._local_p = torch.stack([x[:n_p] for x in local_p]).float()
        self._local_d = torch.stack([x[:n_d] for x in local_d]).float()
        self._coarse_p, self._fine_p = _split(config.proximal_steps)
        self._coarse_d, self._fine_d = _split(config.distal_steps)

    @staticmethod
    def _stack_tables(kinematics, joints_p, joints_d) -> dict[str, torch.Tensor]:
        out = {}
        for suffix, joints in (("p", joints_p), ("d", joints_d)):
            for name in ("joint_K", "joint_K2", "joint_X_PJ", "joint_X_JC"):
                out[f"{name}_{suffix}"] = getattr(kinematics, name)[joints].float()
        return out

    def _joints(self, suffix: str, values: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """X_PC of each finger's proximal ('p') or distal ('d') joint at angles ``values``
        (n x 3): rotations n x 3 x 3 x 3, offsets n x 3 x 3."""
        tb = self._tables
        K, K2 = tb[f"joint_K_{suffix}"], tb[f"joint_K2_{suffix}"]
        X_PJ, X_JC = tb[f"joint_X_PJ_{suffix}"], tb[f"joint_X_JC_{suffix}"]
        s, c = torch.sin(values)[..., None, None], torch.cos(values)[..., None, None]
        R_q = torch.eye(3, dtype=values.dtype) + s * K + (1.0 - c) * K2
        R = X_PJ[:, :3, :3] @ R_q @ X_JC[:, :3, :3]
        t = (X_PJ[:, :3, :3] @ (R_q @ X_JC[:, :3, 3:])).squeeze(-1) + X_PJ[:, :3, 3]
        return R, t

    def _gaps(self, R_K, t_K, proximal, distal, volumes, index, X_OF,
              distal_only: bool, table_F=None) -> torch.Tensor:
        """Smallest signed distance (n x 3) of each finger's samples at joint angles (n x 3)
        to the object, or to the table plane ``table_F`` (n x 4 in F: normal, offset) where it
        is nearer; R_K (n x 3 x 3 x 3), t_K (n x 3 x 3): the knuckle poses in the hand's
        frame F."""
        Rp, tp = self._joints("p", proximal)
        R1 = R_K @ Rp
        t1 = (R_K @ tp[..., None]).squeeze(-1) + t_K
        Rd, td = self._joints("d", distal)
        R2 = R1 @ Rd
        t2 = (R1 @ td[..., None]).squeeze(-1) + t1
        # Straight to the volume's grid coordinates: u = M (R p + t) + m per finger.
        M, m = volumes.normalizer(len(proximal), index, X_OF)
        M = M[:, None]
        parts = [torch.einsum("nfij,fsj->nfsi", M @ R2, self._local_d)
                 + ((M @ t2[..., None]).squeeze(-1) + m[:, None])[:, :, None]]
        if not distal_only:
            parts.append(torch.einsum("nfij,fsj->nfsi", M @ R1, self._local_p)
                         + ((M @ t1[..., None]).squeeze(-1) + m[:, None])[:, :, None])
        u = torch.cat(parts, dim=2)  # n x 3 fingers x S x 3
        n, _, S = u.shape[:3]
        gaps = volumes.sample_normalized(u.reshape(n, 3 * S, 3), index).view(n, 3, S).amin(2)
        if table_F is not None:  # the fingers stop on the table as on the object
            normal = table_F[:, None, :3]  # n x 1 x 3, for the 3 fingers

            def heights(R_link, t_link, local):  # n x 3 fingers x S, less the offset
                tilted = (normal[:, :, None, :] @ R_link).squeeze(-2)  # n x 3 x 3
                return torch.einsum("nfi,fsi->nfs", tilted, local) \
                    + (t_link * normal).sum(-1)[..., None]

            lows = [heights(R2, t2, self._local_d)]
            if not distal_only:
                lows.append(heights(R1, t1, self._local_p))
            gaps = torch.minimum(gaps, torch.cat(lows, dim=2).amin(2) + table_F[:, 3:])
        return gaps

    def _sweep(self, poses, lo: torch.Tensor, hi: torch.Tensor, fixed: torch.Tensor,
               distal: bool, coarse: int, fine: int, volumes, index, X_OF,
               table_F=None) -> torch.Tensor:
        """Per hand and finger (B x 3) the first angle in [lo, hi] within ``offset``: ``coarse``
        steps, then ``fine`` steps between the last clear coarse step and the first touching
        one; ``hi`` where none touches, ``lo`` where the start already does."""
        B = lo.shape[0]
        R_K = poses[:, self._knuckle, :3, :3]
        t_K = poses[:, self._knuckle, :3, 3]
        a, b = lo, hi
        for steps, refine in ((coarse, False), (fine, True)):
            fractions = torch.linspace(0.0, 1.0, steps, dtype=lo.dtype)
            angles = a[:, None] + fractions[None, :, None] * (b - a)[:, None]  # B x steps x 3
            flat = angles.reshape(-1, 3)
            other = _repeat(fixed, steps)
            gaps = self._gaps(_repeat(R_K, steps), _repeat(t_K, steps),
                              other if distal else flat, flat if distal else other, volumes,
                              _repeat(index, steps), _repeat(X_OF, steps),
                              distal, _repeat(table_F, steps)).view(B, steps, 3)
            touching = gaps < self.config.offset
            any_touch = touching.any(1)
            first = torch.where(any_touch, touching.float().argmax(1),
                                torch.full((B, 3), steps - 1))
            if not refine:
                start_touch = any_touch & (first == 0)
                done_hi = ~any_touch
                a = torch.gather(angles, 1, torch.clamp(first - 1, min=0)[:, None]).squeeze(1)
                b = torch.gather(angles, 1, first[:, None]).squeeze(1)
            else:
                chosen = torch.where(any_touch,
                                     torch.gather(angles, 1, first[:, None]).squeeze(1), b)
        return torch.where(start_touch, lo, torch.where(done_hi, hi, chosen))

    def forward(self, q: torch.Tensor, R: torch.Tensor, T: torch.Tensor, volumes: SdfVolumes,
                index: torch.Tensor | None = None, X_OF: torch.Tensor | None = None,
                table_O: torch.Tensor | None = None, chunk: int | None = None,
                should_stop: Callable[[], bool] | None = None) -> torch.Tensor:
        """Refined joints (B x 7): q's spread (with its gradient), proximal and distal joints
        closed onto the object from open. R: B x 3 x 3 and T: B x 3, the hand in frame F;
        X_OF: B x 4 x 4 from F to the volumes' object frames (None: F is O); index: volume per
        row (None: row b uses volume b, or volume 0 when there is one); table_O: B x 4, the
        table plane (n . p + offset >= 0 above it) in the object frame O, or None: a finger
        stops within ``offset`` of the table as of the object (the real fingers stop on it).
        ``chunk``: the sweeps run on this many rows at a time (None: all; each row's result
        is its own), ``should_stop`` (None: never) read before each chunk: when it returns
        True, :class:`models.errors.ModelsStopped`."""
        with torch.no_grad():
            qd = q.detach().float()
            zeros = torch.zeros_like(qd[:, 1:4])
            poses = self.kinematics.link_poses(torch.cat([qd[:, :1], zeros, zeros], 1),
                                               T.detach().float(), R.detach().float())
            X = None if X_OF is None else X_OF.float()
            table_F = None if table_O is None else _plane_in(table_O.float(), X)
            if index is None and len(volumes) > 1:
                index = torch.arange(len(q))  # what None means, made explicit for the chunks
            size = len(q) if chunk is None else max(1, int(chunk))
            parts = []
            for start in range(0, len(q), size):
                if should_stop is not None and should_stop():
                    raise ModelsStopped("finger refinement stopped")
                rows = slice(start, start + size)
                parts.append(self._close(poses[rows], zeros[rows], volumes, _rows(index, rows),
                                         _rows(X, rows), _rows(table_F, rows)))
            joints = torch.cat(parts) if parts else torch.zeros_like(qd[:, 1:])
        return torch.cat([q[:, :1], joints.to(q.dtype)], dim=1)

    def _close(self, poses, zeros, volumes, index, X, table_F) -> torch.Tensor:
        """The proximal, then the distal sweep of some rows: their joints 1-6 (n x 6)."""
        cfg = self.config
        proximal = self._sweep(poses, zeros, torch.full_like(zeros, cfg.proximal_max),
                               zeros, False, self._coarse_p, self._fine_p, volumes, index, X,
                               table_F)
        distal = self._sweep(poses, zeros, torch.full_like(zeros, cfg.distal_max),
                             proximal, True, self._coarse_d, self._fine_d, volumes, index, X,
                             table_F)
        return torch.cat([proximal, distal], dim=1)


def _plane_in(plane_O: torch.Tensor, X_OF: torch.Tensor | None) -> torch.Tensor:
    """Planes (B x 4, n . p + offset) in O expressed in F, given X_OF (B x 4 x 4 or None)."""
    if X_OF is None:
        return plane_O
    normal = (X_OF[:, :3, :3].transpose(1, 2) @ plane_O[:, :3, None]).squeeze(-1)
    offset = plane_O[:, 3] + (plane_O[:, None, :3] @ X_OF[:, :3, 3:]).squeeze(-1).squeeze(-1)
    return torch.cat([normal, offset[:, None]], dim=1)


def _rows(x: torch.Tensor | None, rows: slice) -> torch.Tensor | None:
    """Some rows of x (None stays None)."""
    return None if x is None else x[rows]


def _repeat(x: torch.Tensor | None, n: int) -> torch.Tensor | None:
    """Each row n times in a row (None stays None)."""
    return None if x is None else x.repeat_interleave(n, 0)


def _split(steps: int) -> tuple[int, int]:
    """A sweep of ``steps`` equal steps as coarse x fine: about sqrt(steps) coarse steps, and
    fine steps that reach the same resolution inside one coarse interval."""
    coarse = max(2, int(round(math.sqrt(steps))) + 1)
    fine = max(2, int(math.ceil((steps - 1) / (coarse - 1))) + 1)
    return coarse, fine
