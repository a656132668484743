"""Torch models of the Multi-FinGAN stack: differentiable Barrett kinematics (here) and shape
completion (``models.shape_completion``: ``ShapeCompleter``); Multi-FinGAN itself comes later."""

from models.errors import HandModelError, KinematicsInputError, ModelsError
from models.kinematics import (
    BarrettKinematics,
    HandKinematicsConfig,
    HandKinematicsResult,
    axis_angle_to_matrix,
    matrix_to_axis_angle,
)

__all__ = [
    "BarrettKinematics",
    "HandKinematicsConfig",
    "HandKinematicsResult",
    "HandModelError",
    "KinematicsInputError",
    "ModelsError",
    "axis_angle_to_matrix",
    "matrix_to_axis_angle",
]
