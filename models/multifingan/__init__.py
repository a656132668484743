"""Multi-FinGAN (``models.multifingan``): from an RGB-D crop of an object, a multi-label
taxonomy classifier, a generator of Barrett hand poses and spreads, the parameter-free finger
refinement layer on the differentiable kinematics and the object's SDF, and the WGAN critic;
trained with classification, adversarial, contact, interpenetration and orientation losses
(``training``). ``MultiFinGan.load()`` reads the committed checkpoint."""

from models.multifingan.config import (
                                       LossWeights,
                                       MultiFinGanConfig,
                                       MultiFinGanConfigError,
                                       NetworkConfig,
                                       RefinementConfig,
                                       SamplingConfig,
                                       TrainingConfig,
)
from models.multifingan.data import TrainingSet, prepare_image, view_context
from models.multifingan.model import (
                                       DEFAULT_CHECKPOINT,
                                       MultiFinGan,
                                       MultiFinGanCheckpointError,
                                       SampledGrasps,
                                       sphere_rotations,
)
from models.multifingan.refinement import FingerRefinement
from models.multifingan.training import Validator, start_untrained, train
from models.multifingan.volumes import SdfVolumes

__all__ = ["DEFAULT_CHECKPOINT", "FingerRefinement", "LossWeights", "MultiFinGan",
           "MultiFinGanCheckpointError", "MultiFinGanConfig", "MultiFinGanConfigError",
           "NetworkConfig", "RefinementConfig", "SampledGrasps", "SamplingConfig", "SdfVolumes",
           "TrainingConfig",
           "TrainingSet", "Validator", "prepare_image", "sphere_rotations", "start_untrained",
           "train",
           "view_context"]
