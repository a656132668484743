"""Differentiable kinematics of the Barrett BH8-282 hand, built from `sdf/barrett/bh282.sdf`."""

from models.kinematics.barrett import BarrettKinematics, default_sdf_path
from models.kinematics.config import FINGER_PARTS, HandKinematicsConfig, HandKinematicsResult
from models.kinematics.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from models.kinematics.sdf_model import (
    CollisionSpec,
    FrameSpec,
    HandModelSpec,
    JointSpec,
    MimicSpec,
    rpy_to_matrix,
)
from models.kinematics.sdf_tree import load_hand_model
from models.kinematics.surface import SurfaceSamples, analytic_area, sample_collision

__all__ = [
    "FINGER_PARTS",
    "BarrettKinematics",
    "CollisionSpec",
    "FrameSpec",
    "HandKinematicsConfig",
    "HandKinematicsResult",
    "HandModelSpec",
    "JointSpec",
    "MimicSpec",
    "SurfaceSamples",
    "analytic_area",
    "axis_angle_to_matrix",
    "default_sdf_path",
    "load_hand_model",
    "matrix_to_axis_angle",
    "rpy_to_matrix",
    "sample_collision",
]
