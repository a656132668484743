"""Perception on the station's frames: object segmentation (``segment_object``).

Inputs are plain arrays (depth [m], intrinsics ``K`` [px], ``X_WC``, optional RGB), so the same
code runs on the twin's renders and on RealSense frames. See README.md here.
"""

from perception.clustering import ClusterInfo, describe_cluster, euclidean_clusters
from perception.config import (
    AxisAlignedBox,
    ClusterConfig,
    CropConfig,
    FootprintRegion,
    OrientedBox,
    RansacConfig,
    SegmentationConfig,
)
from perception.crop import CropBox, ObjectCrop, crop_object
from perception.errors import (
    PerceptionConfigError,
    PerceptionError,
    SegmentationInputError,
)
from perception.plane import Plane, PlaneFit, fit_table_plane
from perception.point_cloud import PointCloud, depth_to_points_W, valid_depth
from perception.robot_boxes import (
    DEFAULT_ROBOT_INSTANCES,
    ROBOT_BOX_MARGIN,
    robot_exclusion_boxes,
)
from perception.segmentation import (
    SEGMENTATION_STATUSES,
    SegmentationResult,
    segment_object,
)

__all__ = [
    "DEFAULT_ROBOT_INSTANCES",
    "ROBOT_BOX_MARGIN",
    "SEGMENTATION_STATUSES",
    "AxisAlignedBox",
    "ClusterConfig",
    "ClusterInfo",
    "CropBox",
    "CropConfig",
    "FootprintRegion",
    "ObjectCrop",
    "OrientedBox",
    "PerceptionConfigError",
    "PerceptionError",
    "Plane",
    "PlaneFit",
    "PointCloud",
    "RansacConfig",
    "SegmentationConfig",
    "SegmentationInputError",
    "SegmentationResult",
    "crop_object",
    "depth_to_points_W",
    "describe_cluster",
    "euclidean_clusters",
    "fit_table_plane",
    "robot_exclusion_boxes",
    "segment_object",
    "valid_depth",
]
