"""Torch models of the stack: the differentiable Barrett kinematics (``models.kinematics``,
exported here), shape completion (``models.shape_completion``: the ``ShapeCompleter`` seam
and the voxel network ``VoxelShapeCompleter``) and Multi-FinGAN (``models.multifingan``)."""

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
