"""Configs of the shape-completion stage (units in brackets)."""

from __future__ import annotations

from dataclasses import dataclass, field

from models.shape_completion.errors import CompletionInputError


@dataclass(frozen=True)
class VoxelGridConfig:
    """The object-centred, view-aligned voxel grid G.

    Axes of G are the camera's optical axes (x right, y down, z forward = viewing direction).
    Scale is fixed: a cube of ``edge`` metres split into ``resolution`` voxels per side
    (default 0.24 m / 40 = 6 mm voxels); larger objects are clipped. The centre (origin of G)
    is derived from the observed points in camera axes: x, y = the centre of their bounding
    box; z = max(bounding-box centre, nearest observed depth + ``depth_fraction`` x the larger
    in-plane extent), i.e. the hidden back is assumed about as deep as the object is wide.
    """

    resolution: int = 40
    """Voxels per side."""
    edge: float = 0.24
    """Cube edge [m]."""
    depth_fraction: float = 0.5
    """Centre depth behind the nearest observed point, as a fraction of the in-plane extent."""
    min_points: int = 10
    """Fewer observed points than this: the completion returns ``status='too_few_points'``."""

    def __post_init__(self) -> None:
        if self.resolution < 8 or self.resolution % 8:
            raise CompletionInputError(
                f"VoxelGridConfig.resolution must be a multiple of 8 >= 8, got {self.resolution}")
        if self.edge <= 0.0 or self.depth_fraction < 0.0 or self.min_points < 4:
            raise CompletionInputError(
                f"VoxelGridConfig needs edge > 0 m, depth_fraction >= 0, min_points >= 4; got "
                f"{self.edge}, {self.depth_fraction}, {self.min_points}")

    @property
    def pitch(self) -> float:
        """Voxel edge [m]."""
        return self.edge / self.resolution


@dataclass(frozen=True)
class RayCastViewConfig:
    """Synthetic partial views (ray-cast depth) used to make training data."""

    distance: float = 0.8
    """Camera distance [m] from the object centre (D435 over the table)."""
    elevation: float = 0.7853981633974483
    """Camera elevation [rad] above the horizontal (45 deg)."""
    rays: int = 80
    """Rays per side over the object's bounding-sphere silhouette."""
    table_margin: float = 0.003
    """Points less than this [m] above the object's lowest point are dropped (segmentation)."""
    depth_noise: float = 0.0005
    """Standard deviation [m] of Gaussian noise along each ray."""

    def __post_init__(self) -> None:
        if self.distance <= 0.0 or self.rays < 8 or self.table_margin < 0 or self.depth_noise < 0:
            raise CompletionInputError(
                f"RayCastViewConfig needs distance > 0 m, rays >= 8, margins/noise >= 0; "
                f"got {self}")


@dataclass(frozen=True)
class CompletionNetConfig:
    """The 3-D conv encoder-decoder (conv k4 s2 p1, ReLU; FC bottleneck; sigmoid)."""

    encoder_channels: tuple[int, int, int] = (64, 128, 256)
    decoder_channels: tuple[int, int, int] = (64, 32, 16)
    """Channels after the FC layer and after the first two transposed convs."""
    bottleneck: int = 128
    """Width of the fully connected bottleneck."""
    dropout: float = 0.2
    """Dropout on the bottleneck (Monte-Carlo dropout if kept on at inference)."""


@dataclass(frozen=True)
class CompletionConfig:
    """Inference: network threshold, merging and meshing."""

    grid: VoxelGridConfig = field(default_factory=VoxelGridConfig)
    threshold: float = 0.5
    """Occupancy probability of the marching-cubes iso-surface."""
    merge_observed: bool = True
    """Union the prediction with the observed voxels."""
    num_threads: int | None = None
    """torch CPU threads for the network; None leaves the process's setting alone (whoever
    owns the process sizes its threads once: a data worker of two on two cores uses 1)."""
