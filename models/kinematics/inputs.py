"""Validation of the batched inputs of the kinematics layer."""

from __future__ import annotations

import torch

from models.errors import KinematicsInputError


def _check_shape(name: str, x: torch.Tensor, expected: tuple[int | str, ...]) -> None:
    ok = x.dim() == len(expected) and all(
        isinstance(e, str) or s == e for s, e in zip(x.shape, expected, strict=True))
    if not ok:
        shape = "×".join(str(e) for e in expected)
        raise KinematicsInputError(f"{name}: expected shape {shape}, got {tuple(x.shape)}")


def check_inputs(q: torch.Tensor, translation: torch.Tensor, rotation: torch.Tensor,
                 check_finite: bool = True) -> None:
    """Raise KinematicsInputError unless q is B×7, translation B×3 and rotation B×3 (axis-angle)
    or B×3×3 (matrices), all of one floating dtype and device, and (optionally) finite."""
    for name, x in (("q", q), ("translation", translation), ("rotation", rotation)):
        if not isinstance(x, torch.Tensor):
            raise KinematicsInputError(f"{name}: expected a torch.Tensor, got {type(x).__name__}")
        if not x.is_floating_point():
            raise KinematicsInputError(f"{name}: expected a floating dtype, got {x.dtype}")
    _check_shape("q", q, ("B", 7))
    batch = q.shape[0]
    _check_shape("translation", translation, (batch, 3))
    if rotation.dim() == 3:
        _check_shape("rotation (matrices)", rotation, (batch, 3, 3))
    else:
        _check_shape("rotation (axis-angle)", rotation, (batch, 3))
    if len({q.dtype, translation.dtype, rotation.dtype}) != 1:
        raise KinematicsInputError(f"q, translation, rotation must share one dtype, got "
                                   f"{q.dtype}, {translation.dtype}, {rotation.dtype}")
    if len({q.device, translation.device, rotation.device}) != 1:
        raise KinematicsInputError(f"q, translation, rotation must be on one device, got "
                                   f"{q.device}, {translation.device}, {rotation.device}")
    if check_finite:
        finite = torch.stack([torch.isfinite(x).all() for x in (q, translation, rotation)])
        if not bool(finite.all()):
            names = ("q", "translation", "rotation")
            bad = [n for n, f in zip(names, finite.tolist(), strict=True) if not f]
            raise KinematicsInputError(f"non-finite (NaN/inf) values in {bad}")


def check_joint_batch(name: str, x: torch.Tensor, width: int) -> None:
    if not isinstance(x, torch.Tensor) or not x.is_floating_point():
        raise KinematicsInputError(f"{name}: expected a floating torch.Tensor")
    _check_shape(name, x, ("B", width))
