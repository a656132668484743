"""Small pose helpers shared by the calibration modules (OpenCV <-> Drake, pose errors)."""

from __future__ import annotations

import cv2
import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

__all__ = ["pose_error", "rigid_from_rvec", "rvec_from_rigid"]


def rigid_from_rvec(rvec, tvec) -> RigidTransform:
    """``RigidTransform`` from an OpenCV Rodrigues vector [rad] and translation [m]."""
    R, _ = cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3, 1))
    return RigidTransform(RotationMatrix(R), np.asarray(tvec, dtype=float).reshape(3))


def rvec_from_rigid(X: RigidTransform) -> tuple[np.ndarray, np.ndarray]:
    """(Rodrigues vector [rad], translation [m]) of ``X``, each of shape (3,)."""
    rvec, _ = cv2.Rodrigues(X.rotation().matrix())
    return rvec.reshape(3), X.translation().copy()


def pose_error(X_a: RigidTransform, X_b: RigidTransform) -> tuple[float, float]:
    """(translation error [m], rotation error [rad]) between two poses of the same frame."""
    distance = float(np.linalg.norm(X_a.translation() - X_b.translation()))
    angle = X_a.rotation().InvertAndCompose(X_b.rotation()).ToAngleAxis().angle()
    return distance, float(angle)
