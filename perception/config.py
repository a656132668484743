"""Configuration of the object segmentation: every threshold with its unit.

Defaults fit the simulated twin (D435 colour frame, 640x480, ~0.85 m from the table centre,
with the D435's depth noise of ``station.twin.depth_noise``: ~2-4 mm RMS at 0.8-1.1 m) and the cell
of ``station.scenario`` (table top = world z = 0, ChArUco board at x 0.20..0.48, y -0.20..0.00 m,
Panda base at the origin). ``table_margin`` and ``ransac.refine_threshold`` follow the depth
noise (about twice its RMS on the table): a noisier sensor needs them raised.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.errors import PerceptionConfigError

__all__ = [
    "AxisAlignedBox",
    "ClusterConfig",
    "CropConfig",
    "FootprintRegion",
    "OrientedBox",
    "RansacConfig",
    "SegmentationConfig",
    "board_footprint",
]


def _pair(name: str, values) -> tuple[float, float]:
    lo, hi = (float(v) for v in values)
    if not lo < hi:
        raise PerceptionConfigError(f"{name} must be (min, max) with min < max, got {values}")
    return lo, hi


@dataclass(frozen=True)
class AxisAlignedBox:
    """A world-frame axis-aligned box: ``x``, ``y``, ``z`` ranges (min, max) [m]."""

    x: tuple[float, float]
    y: tuple[float, float]
    z: tuple[float, float]

    def __post_init__(self) -> None:
        for axis in ("x", "y", "z"):
            object.__setattr__(self, axis, _pair(f"AxisAlignedBox.{axis}", getattr(self, axis)))

    def contains(self, points_W: np.ndarray) -> np.ndarray:
        """Boolean mask of the rows of ``points_W`` (N x 3) [m] inside the box (closed)."""
        lower = np.array([self.x[0], self.y[0], self.z[0]])
        upper = np.array([self.x[1], self.y[1], self.z[1]])
        return np.all((points_W >= lower) & (points_W <= upper), axis=1)


@dataclass(frozen=True)
class OrientedBox:
    """A box with pose ``X_WB`` (4x4 homogeneous, world frame) and ``half_extents`` [m] along
    its own axes, e.g. one per robot link (see :mod:`perception.robot_boxes`)."""

    X_WB: np.ndarray
    half_extents: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        X_WB = np.asarray(self.X_WB, dtype=float)
        half = np.asarray(self.half_extents, dtype=float)
        if X_WB.shape != (4, 4) or half.shape != (3,) or np.any(half < 0):
            raise PerceptionConfigError(
                f"OrientedBox {self.name!r} needs X_WB 4x4 and 3 half_extents >= 0 [m], got "
                f"shapes {X_WB.shape}, {half.shape}")
        object.__setattr__(self, "X_WB", X_WB)
        object.__setattr__(self, "half_extents", half)

    def contains(self, points_W: np.ndarray) -> np.ndarray:
        """Boolean mask of the rows of ``points_W`` (N x 3) [m] inside the box."""
        p_B = (points_W - self.X_WB[:3, 3]) @ self.X_WB[:3, :3]
        return np.all(np.abs(p_B) <= self.half_extents, axis=1)


@dataclass(frozen=True)
class FootprintRegion:
    """A region to remove that lies on the table: world ``x``, ``y`` ranges [m] and everything
    lower than ``max_height`` [m] above the fitted table plane (e.g. the ChArUco board)."""

    x: tuple[float, float]
    y: tuple[float, float]
    max_height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _pair("FootprintRegion.x", self.x))
        object.__setattr__(self, "y", _pair("FootprintRegion.y", self.y))
        if self.max_height <= 0.0:
            raise PerceptionConfigError(
                f"FootprintRegion.max_height must be > 0 m, got {self.max_height}")

    def contains(self, points_W: np.ndarray, height: np.ndarray) -> np.ndarray:
        x, y = points_W[:, 0], points_W[:, 1]
        return ((x >= self.x[0]) & (x <= self.x[1]) & (y >= self.y[0]) & (y <= self.y[1])
                & (height < self.max_height))


@dataclass(frozen=True)
class RansacConfig:
    """Seeded RANSAC fit of the table plane."""

    iterations: int = 200
    """Candidate planes (3-point samples), scored all at once."""
    threshold: float = 0.0025
    """[m] inlier distance (MSAC truncation) while scoring candidates; below the board's 5 mm
    thickness, so a plane between table and board does not score."""
    refine_threshold: float = 0.003
    """[m] inlier distance of the least-squares refits around the best candidate (about the
    depth noise's RMS on the table, so the refit keeps most of the table's points)."""
    refits: int = 3
    """Least-squares refits at ``refine_threshold``."""
    score_points: int = 4000
    """Random subset of the workspace points the candidates are scored on."""
    refit_points: int = 20000
    """Random subset of the workspace points the least-squares refits use."""
    max_tilt: float = np.deg2rad(25.0)
    """[rad] largest angle between a candidate's normal and world +z (the table is level)."""
    min_inlier_fraction: float = 0.2
    """Fewer inliers (fraction of the workspace points) than this: no table found."""

    def __post_init__(self) -> None:
        if self.iterations < 1 or self.refits < 0 or min(self.score_points, self.refit_points) < 3:
            raise PerceptionConfigError(
                f"RansacConfig needs iterations >= 1, refits >= 0, score_points and "
                f"refit_points >= 3, got {self.iterations}, {self.refits}, "
                f"{self.score_points}, {self.refit_points}")
        if self.threshold <= 0.0 or self.refine_threshold <= 0.0:
            raise PerceptionConfigError(
                f"RansacConfig thresholds must be > 0 m, got threshold={self.threshold}, "
                f"refine_threshold={self.refine_threshold}")
        if not 0.0 < self.max_tilt <= np.pi / 2:
            raise PerceptionConfigError(
                f"RansacConfig.max_tilt must be in (0, pi/2] rad, got {self.max_tilt}")


@dataclass(frozen=True)
class ClusterConfig:
    """Euclidean clustering: points are binned into ``voxel`` cubes, voxel centroids closer than
    ``radius`` are linked (KD-tree), connected components are the clusters."""

    radius: float = 0.01
    """[m] link distance between voxel centroids (> voxel size)."""
    voxel: float = 0.003
    """[m] edge of the binning voxel (speed; 0 clusters the raw points)."""
    min_points: int = 150
    """Clusters with fewer points are noise (not objects, not reported)."""

    def __post_init__(self) -> None:
        if self.radius <= 0.0 or self.voxel < 0.0 or self.min_points < 1:
            raise PerceptionConfigError(
                f"ClusterConfig needs radius > 0 m, voxel >= 0 m, min_points >= 1, got "
                f"{self.radius}, {self.voxel}, {self.min_points}")
        if self.voxel >= self.radius:
            raise PerceptionConfigError(
                f"ClusterConfig.voxel ({self.voxel} m) must be smaller than radius "
                f"({self.radius} m)")


@dataclass(frozen=True)
class CropConfig:
    """The network's input crop: a square window centred on the object's mask, ``size`` px on
    a side, enlarged (then resized to ``size``) when the object's mask box times ``padding``
    does not fit."""

    size: int = 256
    """[px] side of the output crop."""
    padding: float = 1.2
    """Window side >= ``padding`` x the longer side of the object's mask bounding box."""

    def __post_init__(self) -> None:
        if self.size < 8 or self.padding < 1.0:
            raise PerceptionConfigError(
                f"CropConfig needs size >= 8 px and padding >= 1, got {self.size}, "
                f"{self.padding}")


def _default_workspace() -> AxisAlignedBox:
    return AxisAlignedBox(x=(0.20, 0.95), y=(-0.40, 0.40), z=(-0.05, 0.40))


BOARD_BODY_SIZE = (0.30, 0.22, 0.005)
"""[m] the ChArUco board's box (``sdf/charuco_board``: the 0.28 x 0.20 m pattern plus a 10 mm
border), centred at ``BOARD_BODY_CENTER_B`` in the board frame B (pattern corner)."""
BOARD_BODY_CENTER_B = (0.14, 0.10, 0.0025)
DEFAULT_X_WB = ((1.0, 0.0, 0.0, 0.20), (0.0, -1.0, 0.0, 0.0), (0.0, 0.0, -1.0, 0.005),
                (0.0, 0.0, 0.0, 1.0))
"""The scenario's default board pose (``station.scenario.BoardConfig``): at (0.2, 0, 0.005) m,
rolled 180 deg (printed face up)."""


def board_footprint(X_WB=DEFAULT_X_WB, margin: float = 0.005,
                    max_height: float = 0.009) -> FootprintRegion:
    """The world x-y bounds of the board's box at pose ``X_WB`` (4x4, e.g. from calibration),
    grown by ``margin`` [m]; removed up to ``max_height`` [m] above the table (board 5 mm)."""
    X_WB = np.asarray(X_WB, dtype=float)
    half = np.array(BOARD_BODY_SIZE) / 2.0
    corners_B = np.array(BOARD_BODY_CENTER_B) + half * np.array(
        [[sx, sy, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    corners_W = corners_B @ X_WB[:3, :3].T + X_WB[:3, 3]
    lower, upper = corners_W.min(axis=0) - margin, corners_W.max(axis=0) + margin
    return FootprintRegion(x=(lower[0], upper[0]), y=(lower[1], upper[1]),
                           max_height=max_height)


def _default_board() -> FootprintRegion:
    return board_footprint()


@dataclass(frozen=True)
class SegmentationConfig:
    """Everything :func:`perception.segment_object` needs besides the frame."""

    depth_range: tuple[float, float] = (0.1, 3.0)
    """[m] valid depth; NaN, inf, <= 0 and values outside are ignored (D435 z16 range)."""
    workspace: AxisAlignedBox = field(default_factory=_default_workspace)
    """World-frame box the table plane is fitted in and the object must lie in."""
    table_margin: float = 0.005
    """[m] points less than this above the fitted table plane are table (about twice the depth
    noise's RMS: at 3 mm, table pixels next to the object leaked into its mask, precision 0.965
    on the 5 cm box; at 5 mm, >= 0.997 on the primitives and 4 EGAD objects)."""
    max_outside_points: int = 20000
    """Points outside the workspace that the explanation of a ``no_object`` clusters at most
    (a random subset, seeded by ``seed``)."""
    board: FootprintRegion | None = field(default_factory=_default_board)
    """Region of the ChArUco board (5 mm thick, lying on the table) to remove; None: none.
    Default: :func:`board_footprint` of the scenario's default board pose."""
    exclusion_boxes: tuple[OrientedBox, ...] = ()
    """World-frame boxes to remove, e.g. around the robot's links at their measured pose."""
    ransac: RansacConfig = field(default_factory=RansacConfig)
    cluster: ClusterConfig = field(default_factory=ClusterConfig)
    crop: CropConfig = field(default_factory=CropConfig)
    seed: int = 0
    """Seed of the RANSAC sampling (results are deterministic for a given seed)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "depth_range", _pair("depth_range", self.depth_range))
        if self.depth_range[0] <= 0.0:
            raise PerceptionConfigError(f"depth_range must start > 0 m, got {self.depth_range}")
        if self.table_margin < 0.0:
            raise PerceptionConfigError(f"table_margin must be >= 0 m, got {self.table_margin}")
        object.__setattr__(self, "exclusion_boxes", tuple(self.exclusion_boxes))
