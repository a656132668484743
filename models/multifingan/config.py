"""Settings of Multi-FinGAN (``models.multifingan``), with units; the loss weights and the
training schedule follow the paper (classification 1, adversarial 1 with gradient penalty 10,
contact 100, interpenetration 100, orientation 1; the generator updated every 5th batch;
Adam at 1e-4 with a linear decay)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from cell.barrett import DISTAL_MAX, PROXIMAL_MAX
from models.errors import ModelsError

__all__ = ["LossWeights", "MultiFinGanConfig", "MultiFinGanConfigError", "NetworkConfig",
           "RefinementConfig", "SamplingConfig", "TrainingConfig"]


class MultiFinGanConfigError(ModelsError):
    """A Multi-FinGAN setting is out of its range."""


@dataclass(frozen=True)
class RefinementConfig:
    """The parameter-free finger refinement: the proximal joints sweep from open to
    ``proximal_max`` [rad] in ``proximal_steps`` steps, then the distal joints from their start
    to ``distal_max`` [rad] in ``distal_steps`` steps; each finger stops at the first step where
    a sample of its moving links is within ``offset`` [m] of the object (the step is small
    enough that the finger cannot pass through ``offset`` in one step: 0.05 rad moves a
    fingertip ~ 6 mm). ``points_per_link``: samples of each finger link used by the sweep."""

    offset: float = 0.005
    proximal_max: float = PROXIMAL_MAX
    proximal_steps: int = 49
    distal_max: float = DISTAL_MAX
    distal_steps: int = 17
    points_per_link: int = 40
    def __post_init__(self) -> None:
        if self.offset <= 0 or self.proximal_steps < 2 or self.distal_steps < 2 \
                or self.points_per_link < 1:
            raise MultiFinGanConfigError("refinement needs offset > 0 m, >= 2 steps per sweep "
                                         "and >= 1 point per link")


@dataclass(frozen=True)
class SamplingConfig:
    """How grasps are drawn at inference (the caller's choice, not stored with a checkpoint).

    ``pregrasp_gap`` [rad]: the pre-grasp posture handed on (to close-hand and to the robot's
    approach) is the refined posture with each proximal joint opened by this much and the distal
    joints where the TorqueSwitch puts them (``cell.barrett.opened_posture``): as the paper
    executes, the hand arrives with its fingers a small gap short of the object and closes from
    there. 0.1 rad moves a fingertip about 1.2 cm, beside the refinement's 0.5 cm offset.
    ``approach_cone_deg`` [deg]: the initial approach directions are spread evenly over the cap
    of directions within this angle of the table's up direction, seen from the object; used
    when the caller gives the table's up direction. 60 makes the share of approaches within 45
    deg of straight down that of the training data (56 % of the train split's grasps; even
    spreading over a cap of 60 deg gives (1 - cos 45) / (1 - cos 60) = 59 %, over the whole
    half-sphere of 90 deg only 29 %, most of it nearly level with the table, where the hand of
    a small object reaches into it). 90: level with the object's centre at most, never from
    below. ``refine_chunk``: grasps the finger refinement sweeps at a time, between reads of
    ``MultiFinGan.sample``'s ``should_stop`` (about 0.3 s for 128 here; the grasps do not
    depend on it)."""

    pregrasp_gap: float = 0.1
    approach_cone_deg: float = 60.0
    refine_chunk: int = 128

    def __post_init__(self) -> None:
        if not 0.0 <= self.pregrasp_gap <= PROXIMAL_MAX:
            raise MultiFinGanConfigError(f"pregrasp_gap must be in [0, {PROXIMAL_MAX}] rad, got "
                                         f"{self.pregrasp_gap}")
        if not 0.0 < self.approach_cone_deg <= 180.0:
            raise MultiFinGanConfigError(f"approach_cone_deg must be in (0, 180], got "
                                         f"{self.approach_cone_deg}")
        if self.refine_chunk < 1:
            raise MultiFinGanConfigError(f"refine_chunk must be >= 1 grasp, got "
                                         f"{self.refine_chunk}")


@dataclass(frozen=True)
class NetworkConfig:
    """encoder: ``small`` (a CNN that trains on a CPU) or ``resnet50`` (torchvision's, from
    scratch); ``image_channels``: RGB, relative depth and mask; ``feature``: the image code
    the classifier and the generator read; ``generator_hidden`` / ``discriminator_hidden``:
    widths of the two MLPs; ``rotation_noise`` [rad]: per-component std of the axis-angle
    noise that makes a training grasp's initial rotation; ``standoff`` [m]: the generator's
    translation starts this far beyond the object's half extent, against the approach;
    ``critic_translation_scale`` [m]: the critic reads T divided by this (``Discriminator``)."""

    encoder: str = "small"
    encoder_channels: tuple[int, ...] = (32, 64, 128, 256, 256)
    image_channels: int = 5
    feature: int = 128
    generator_hidden: tuple[int, ...] = (256, 256, 256)
    discriminator_hidden: tuple[int, ...] = (48, 32, 16)
    rotation_noise: float = 0.2
    standoff: float = 0.04
    depth_scale: float = 0.05
    critic_translation_scale: float = 0.05

    def __post_init__(self) -> None:
        if self.encoder not in ("small", "resnet50"):
            raise MultiFinGanConfigError(f"encoder must be 'small' or 'resnet50', got "
                                         f"{self.encoder!r}")


@dataclass(frozen=True)
class LossWeights:
    """Weight of each loss; 0 switches it off (the ablation). ``table`` is this project's (not
    one of the paper's losses; its table-free data had no table): the hand below the view's
    table, in metres like the contact loss and weighed as it is."""

    classification: float = 1.0
    adversarial: float = 1.0
    gradient_penalty: float = 10.0
    contact: float = 100.0
    interpenetration: float = 100.0
    orientation: float = 1.0
    table: float = 100.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if value < 0:
                raise MultiFinGanConfigError(f"loss weight {name} must be >= 0, got {value}")


@dataclass(frozen=True)
class TrainingConfig:
    """``epochs`` in all, the learning rate constant for the first ``constant_epochs`` and then
    decaying linearly to 0; ``generator_every``: the generator (and the encoder through it)
    steps every n-th batch, the discriminator and the classifier every batch;
    ``contact_distance`` [m] / ``contact_fraction``: a hand vertex is a contact vertex when it
    is that close to the object in at least that fraction of the training grasps;
    ``contact_dead_zone`` [m]: the contact loss counts a contact vertex this close as touching
    (``losses.contact_loss``; the refinement leaves the fingers 0.5 cm off); ``table_margin``
    [m]: the table loss counts hand samples below the table plane raised by this (the data's
    grasps keep at least this clear of it); validation on
    ``val_objects`` objects (one view each) with ``val_grasps`` grasps, scored by the mean
    epsilon and interpenetration of the ``top_k`` best."""

    epochs: int = 200
    constant_epochs: int = 100
    batch_size: int = 32
    learning_rate: float = 1e-4
    betas: tuple[float, float] = (0.5, 0.999)
    generator_every: int = 5
    contact_distance: float = 0.005
    contact_fraction: float = 0.08
    contact_dead_zone: float = 0.01
    table_margin: float = 0.002
    val_objects: int = 12
    val_grasps: int = 110
    top_k: int = 10
    seed: int = 0
    threads: int = 2
    time_limit_s: float | None = None

    def __post_init__(self) -> None:
        if self.epochs < 1 or not 0 <= self.constant_epochs <= self.epochs \
                or self.batch_size < 2 or self.generator_every < 1:
            raise MultiFinGanConfigError("epochs >= 1, 0 <= constant_epochs <= epochs, "
                                         "batch_size >= 2, generator_every >= 1")


@dataclass(frozen=True)
class MultiFinGanConfig:
    network: NetworkConfig = field(default_factory=NetworkConfig)
    refinement: RefinementConfig = field(default_factory=RefinementConfig)
    losses: LossWeights = field(default_factory=LossWeights)
    training: TrainingConfig = field(default_factory=TrainingConfig)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> MultiFinGanConfig:
        def tup(d: dict) -> dict:
            return {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        refinement = {k: v for k, v in data["refinement"].items() if k not in _RETIRED}
        # What checkpoints made before a setting existed were trained with.
        network = {**_LEGACY["network"], **data["network"]}
        training = {**_LEGACY["training"], **data["training"]}
        losses = {**_LEGACY["losses"], **data["losses"]}
        return cls(NetworkConfig(**tup(network)), RefinementConfig(**tup(refinement)),
                   LossWeights(**tup(losses)), TrainingConfig(**tup(training)))


_RETIRED = ("pregrasp_open", "pregrasp_backoff")
"""Refinement settings of older checkpoints that now belong to ``SamplingConfig``."""
_LEGACY = {"network": {"critic_translation_scale": 1.0},
           "training": {"contact_dead_zone": 0.0},
           "losses": {"table": 0.0}}
"""The values of later settings that older checkpoints (which do not name them) trained with."""
