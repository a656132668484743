"""Multi-FinGAN's networks: an image encoder, the multi-label taxonomy classifier, the
generator of hand poses and spreads, and the WGAN discriminator.

Frames. A view's grasps live in its frame V: origin at the estimated object centre (the
completed mesh's centroid), axes of the camera C (x right, y down, z forward). The image fixes
V, so one image always means the same grasps in V, wherever the camera stood.

The generator reads the image code, the class (one-hot and its average posture), an initial
rotation R0 (axis-angle, in V) and the object's position in C and extent, and returns the hand
rotation R = exp(dR) R0, the translation T = -(half extent + standoff) z_R0 + dT (the palm in
front of the object, along the approach axis z of R0) and the spread
pi * sigmoid(logit(spread_c / pi) + ds) about the class's average spread.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from cell.taxonomy import CLASS_AVERAGE_RAD, GRASP_CLASSES
from models.kinematics import axis_angle_to_matrix, matrix_to_axis_angle
from models.multifingan.config import NetworkConfig

__all__ = ["Discriminator", "Generator", "ImageEncoder", "MultiFinGanNet", "NUM_CLASSES"]

NUM_CLASSES = len(GRASP_CLASSES)


class ImageEncoder(nn.Module):
    """``small``: strided 3x3 convolutions (the first 8x8 stride 4) with group norm, global
    average pooling and a linear layer to ``feature``; ``resnet50``: torchvision's, untrained."""

    def __init__(self, config: NetworkConfig) -> None:
        super().__init__()
        if config.encoder == "resnet50":
            from torchvision.models import resnet50  # optional, GPU runs
            net = resnet50(weights=None)
            net.conv1 = nn.Conv2d(config.image_channels, 64, 7, 2, 3, bias=False)
            net.fc = nn.Linear(2048, config.feature)
            self.net = net
        else:
            layers, c_in = [], config.image_channels
            for i, c_out in enumerate(config.encoder_channels):
                kernel, stride, pad = (8, 4, 2) if i == 0 else (3, 2, 1)
                layers += [nn.Conv2d(c_in, c_out, kernel, stride, pad),
                           nn.GroupNorm(8, c_out), nn.ReLU(inplace=True)]
                c_in = c_out
            layers += [nn.AdaptiveAvgPool2d(1), nn.Flatten(), nn.Linear(c_in, config.feature),
                       nn.ReLU(inplace=True)]
            self.net = nn.Sequential(*layers)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        return self.net(image)


def _mlp(sizes: list[int], norm: bool = False) -> nn.Sequential:
    layers = []
    for a, b in zip(sizes[:-1], sizes[1:], strict=True):
        layers.append(nn.Linear(a, b))
        if norm:
            layers.append(nn.LayerNorm(b))
        layers.append(nn.LeakyReLU(0.2) if norm else nn.ReLU())
    return nn.Sequential(*layers)


class Generator(nn.Module):
    CONTEXT = 6  # object centre in C (3) and extent (3)

    def __init__(self, config: NetworkConfig) -> None:
        super().__init__()
        self.config = config
        width = config.feature + 2 * NUM_CLASSES + 3 + self.CONTEXT
        self.body = _mlp([width, *config.generator_hidden])
        self.head = nn.Linear(config.generator_hidden[-1], 7)  # dR, dT, d spread
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)
        self.register_buffer("class_q", torch.tensor(CLASS_AVERAGE_RAD, dtype=torch.float32),
                             persistent=False)

    def forward(self, feature: torch.Tensor, grasp_class: torch.Tensor, R0: torch.Tensor,
                centre_C: torch.Tensor, extent: torch.Tensor):
        """Returns (R B x 3 x 3, T B x 3 [m], spread B [rad]) in V."""
        onehot = nn.functional.one_hot(grasp_class, NUM_CLASSES).to(feature.dtype)
        class_q = self.class_q[grasp_class].to(feature.dtype)
        x = torch.cat([feature, onehot, class_q, matrix_to_axis_angle(R0), centre_C, extent], 1)
        out = self.head(self.body(x))
        R = axis_angle_to_matrix(out[:, :3]) @ R0
        reach = 0.5 * extent.amax(dim=1, keepdim=True) + self.config.standoff
        T = -reach * R0[:, :, 2] + out[:, 3:6]
        base = class_q[:, 0].clamp(0.05, math.pi - 0.05) / math.pi
        spread = math.pi * torch.sigmoid(torch.logit(base) + out[:, 6])
        return R, T, spread


class Discriminator(nn.Module):
    """Critic on (axis-angle of R [rad], spread [rad], T / translation scale) of a grasp in V.
    T in metres would be a hundred times smaller than the angles: under the gradient penalty's
    unit slope the critic could then hardly tell a grasp 1 cm off from a real one."""

    def __init__(self, config: NetworkConfig) -> None:
        super().__init__()
        self.body = _mlp([7, *config.discriminator_hidden], norm=True)
        self.head = nn.Linear(config.discriminator_hidden[-1], 1)

    @staticmethod
    def features(R: torch.Tensor, T: torch.Tensor, spread: torch.Tensor,
                 translation_scale: float = 1.0) -> torch.Tensor:
        """B x 7: axis-angle of R, spread, T / ``translation_scale`` [m]."""
        return torch.cat([matrix_to_axis_angle(R), spread[:, None], T / translation_scale], 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.body(x)).squeeze(-1)


class MultiFinGanNet(nn.Module):
    """Encoder, classifier (7 logits), generator and discriminator in one module."""

    def __init__(self, config: NetworkConfig) -> None:
        super().__init__()
        self.config = config
        self.encoder = ImageEncoder(config)
        self.classifier = nn.Linear(config.feature, NUM_CLASSES)
        self.generator = Generator(config)
        self.discriminator = Discriminator(config)
