"""Settings of the Multi-FinGAN training data (``grasp_data``), with units."""

from __future__ import annotations

from dataclasses import dataclass

from cell.barrett import PAD_FRICTION
from grasp_data.errors import GraspDataError
from models.multifingan.config import SamplingConfig
from motion.plan import MotionPlanConfig


@dataclass(frozen=True)
class GraspSearchConfig:
    """How each object's grasps are found and kept.

    Sources: ``sampler`` batches of ``batch`` candidates, each the palm facing an area-uniform
    surface point along its inward normal with a random roll and the spread of a random
    taxonomy class's average posture +- ``spread_jitter`` [rad], in three kinds:
    a ``palm_fraction`` with open fingers and the palm ``palm_standoff`` [m] from the surface,
    so that it touches as in power grasps (those whose finger links start inside the object are
    dropped before they are closed: on flat faces the spread knuckles stand out of the palm's
    plane); a ``contact_fraction`` with the proximal joints
    pre-flexed by a uniform angle up to ``preflex_max`` [rad], backed off along the approach
    axis to the first of ``approach_step`` [m] steps (up to ``approach_max``) where the hand is
    ``approach_gap`` [m] clear of the object and clear of the table (GraspIt!'s "approach until
    contact"), then a further uniform 0 to ``approach_extra`` [m]; the rest with open fingers
    and the palm a uniform ``standoff`` [m] away, so the fingertips close on the object as in
    precision grasps. Batches run until ``target`` grasps are kept, ``max_batches`` were
    tried, or ``stale_batches`` batches in a row each kept fewer than ``stale_kept`` (0: never;
    thin objects such as a fork kept 1-22 grasps in 10 batches, 260-500 s, measured); and
    ``sa_runs`` runs of the
    simulated-annealing baseline (``sa_iterations`` each, None: GraspIt!'s full schedule; none
    by default: a run took 60-130 s of an object's 130-310 s and gave 2-12 of its grasps, while
    palm candidates at ``palm_fraction`` 0.6 give as many palm contacts, measured on 12 and 4
    train objects).
    The table is checked with the posture each candidate actually starts from: a hand whose
    open fingers would reach into the table has them pre-flexed by the least multiple of
    ``table_preflex_step`` [rad] (up to ``table_preflex_max``) that keeps every sample
    ``table_clearance`` above it at the grasp pose and backed off by ``approach_backoff`` [m]
    along its approach (where the robot's approach starts); only hands that no pre-flex clears
    are dropped (flat open fingers rule out most side approaches of low objects). Symmetry
    augmentation: when the object is symmetric under rotations about the vertical axis through
    its centroid (``symmetry_tolerance`` [m] mean surface deviation), each kept grasp is also
    tried at up to ``symmetry_copies`` rotated copies (every 1/k turn for a k-fold symmetry,
    evenly spread angles for a body of revolution), kept by the same rules.
    Kept: force closure after close-hand at friction ``mu`` [-] with epsilon at least
    ``min_epsilon`` (below it the margin is the quality LP's rounding: a grasp kept at 1e-11
    re-evaluated to 0, measured), interpenetration at most
    ``max_interpenetration_cm3`` [cm^3], every hand sample at least ``table_clearance`` [m] above
    the table plane of the object's upright resting pose, both closed and in the posture the
    robot arrives in (closed, opened by ``pregrasp_gap`` [rad]; also backed off by
    ``approach_backoff``), and pairwise at least ``min_translation`` [m] or
    ``min_rotation_deg`` [deg] apart from every grasp kept before it (in order of falling
    epsilon)."""

    target: int = 120
    batch: int = 550
    max_batches: int = 10
    stale_batches: int = 3
    stale_kept: int = 2
    standoff: tuple[float, float] = (0.03, 0.11)
    palm_standoff: tuple[float, float] = (0.0, 0.0015)
    palm_fraction: float = 0.6
    contact_fraction: float = 0.25
    preflex_max: float = 0.8
    approach_step: float = 0.005
    approach_max: float = 0.15
    approach_gap: float = 0.003
    approach_extra: float = 0.01
    spread_jitter: float = 0.15
    sa_runs: int = 0
    sa_iterations: int | None = None
    mu: float = PAD_FRICTION
    min_epsilon: float = 1e-6
    max_interpenetration_cm3: float = 0.5
    table_clearance: float = 0.002
    table_preflex_step: float = 0.2
    table_preflex_max: float = 1.6
    approach_backoff: float = MotionPlanConfig().pregrasp_distance
    pregrasp_gap: float = SamplingConfig().pregrasp_gap
    symmetry_copies: int = 3
    symmetry_tolerance: float = 0.0015
    min_translation: float = 0.01
    min_rotation_deg: float = 15.0
    max_class_share: float = 0.35

    def __post_init__(self) -> None:
        if (self.target < 1 or self.batch < 1 or self.max_batches < 0 or self.sa_runs < 0
                or self.stale_batches < 0 or self.stale_kept < 1):
            raise GraspDataError("target, batch and stale_kept must be >= 1; max_batches, "
                                 "sa_runs and stale_batches >= 0.")
        if self.sa_iterations is not None and self.sa_iterations < 1:
            raise GraspDataError(f"sa_iterations must be >= 1 (or None for the full schedule), "
                                 f"got {self.sa_iterations}.")
        if not (0.0 <= self.palm_fraction and 0.0 <= self.contact_fraction
                and self.palm_fraction + self.contact_fraction <= 1.0):
            raise GraspDataError(f"palm_fraction and contact_fraction must be >= 0 with a sum "
                                 f"<= 1, got {self.palm_fraction}, {self.contact_fraction}.")
        if not (0.0 < self.approach_step <= self.approach_max and self.approach_gap >= 0.0
                and self.approach_extra >= 0.0 and self.preflex_max >= 0.0):
            raise GraspDataError("approach_step must be in (0, approach_max]; approach_gap, "
                                 "approach_extra and preflex_max >= 0.")
        if not 0.0 < self.max_class_share <= 1.0:
            raise GraspDataError(f"max_class_share must be in (0, 1], got "
                                 f"{self.max_class_share}.")
        if not 0.0 < self.mu:
            raise GraspDataError(f"mu must be > 0, got {self.mu}.")
        if not 0.0 <= self.min_epsilon < 1.0:
            raise GraspDataError(f"min_epsilon must be in [0, 1), got {self.min_epsilon}.")
        if not (0.0 < self.table_preflex_step and 0.0 <= self.table_preflex_max
                and self.approach_backoff >= 0.0 and self.pregrasp_gap >= 0.0
                and self.symmetry_copies >= 0 and self.symmetry_tolerance > 0.0):
            raise GraspDataError("table_preflex_step and symmetry_tolerance must be > 0; "
                                 "table_preflex_max, approach_backoff, pregrasp_gap and "
                                 "symmetry_copies >= 0.")


@dataclass(frozen=True)
class RenderedViewConfig:
    """Rendered views: ``count`` per object; the twin's D435 looks at the object from
    ``distance`` [m] at ``elevation_deg`` [deg] above the table and a uniform azimuth in
    ``azimuth_deg`` [deg] about the vertical, measured from the world's -y axis towards +x (the
    default camera's side and the side facing the robot; the robot's base side, where the arm
    hides the object, is left out), the object at a random upright resting pose (redrawn up to
    ``placement_attempts`` times while it collides with the board)."""

    count: int = 20
    distance: tuple[float, float] = (0.55, 0.85)
    elevation_deg: tuple[float, float] = (30.0, 60.0)
    azimuth_deg: tuple[float, float] = (-60.0, 120.0)
    placement_attempts: int = 20

    def __post_init__(self) -> None:
        if self.count < 1:
            raise GraspDataError(f"views must be >= 1, got {self.count}.")
        if not 0.0 < self.elevation_deg[0] <= self.elevation_deg[1] < 90.0:
            raise GraspDataError(f"elevation_deg must be within (0, 90), got "
                                 f"{self.elevation_deg}.")
