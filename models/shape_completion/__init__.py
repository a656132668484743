"""Shape completion: partial object points -> 40^3 occupancy -> watertight mesh in world."""

from models.shape_completion.baselines import (
                                               COMPLETION_METHODS,
                                               DEFAULT_COMPLETION,
                                               HullCompleter,
                                               convex_hull_completion,
                                               make_completer,
                                               mirror_completion,
                                               mirror_points,
)
from models.shape_completion.checkpoint import DEFAULT_CHECKPOINT, load_checkpoint, save_checkpoint
from models.shape_completion.config import (
                                               CompletionConfig,
                                               CompletionNetConfig,
                                               RayCastViewConfig,
                                               VoxelGridConfig,
)
from models.shape_completion.dataset import (
                                               PartialView,
                                               load_samples,
                                               object_samples,
                                               sample_view,
                                               save_samples,
)
from models.shape_completion.errors import (
                                               CheckpointError,
                                               CompletionInputError,
                                               ShapeCompletionError,
)
from models.shape_completion.evaluation import METHODS, ViewScore, score_view, summarize
from models.shape_completion.inference import (
    CompletionResult,
    ShapeCompleter,
    VoxelShapeCompleter,
)
from models.shape_completion.meshing import grid_to_mesh
from models.shape_completion.metrics import chamfer_distance, mesh_iou
from models.shape_completion.network import CompletionNet
from models.shape_completion.training import (
    EpochStats,
    TrainConfig,
    TrainStart,
    converged,
    evaluate,
    train,
)
from models.shape_completion.voxels import (
                                               GridFrame,
                                               grid_frame_from_view,
                                               voxel_centres,
                                               voxel_iou,
                                               voxelize_mesh,
                                               voxelize_points,
)

__all__ = [
    "COMPLETION_METHODS",
    "DEFAULT_COMPLETION",
    "HullCompleter",
    "make_completer",
    "CheckpointError",
    "CompletionConfig",
    "CompletionInputError",
    "CompletionNet",
    "CompletionNetConfig",
    "CompletionResult",
    "DEFAULT_CHECKPOINT",
    "EpochStats",
    "GridFrame",
    "METHODS",
    "PartialView",
    "ShapeCompleter",
    "VoxelShapeCompleter",
    "ShapeCompletionError",
    "TrainConfig",
    "TrainStart",
    "converged",
    "RayCastViewConfig",
    "ViewScore",
    "VoxelGridConfig",
    "chamfer_distance",
    "convex_hull_completion",
    "evaluate",
    "grid_frame_from_view",
    "grid_to_mesh",
    "load_checkpoint",
    "load_samples",
    "mesh_iou",
    "mirror_completion",
    "mirror_points",
    "object_samples",
    "sample_view",
    "save_checkpoint",
    "save_samples",
    "score_view",
    "summarize",
    "train",
    "voxel_centres",
    "voxel_iou",
    "voxelize_mesh",
    "voxelize_points",
]
