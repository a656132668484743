"""The 3-D convolutional encoder-decoder of the completion network (Varley et al. style)."""

from __future__ import annotations

import torch
from torch import nn

from models.shape_completion.config import CompletionNetConfig
from models.shape_completion.errors import CompletionInputError


class CompletionNet(nn.Module):
    """``(B, 1, R, R, R)`` observed occupancy -> ``(B, 1, R, R, R)`` logits (sigmoid -> prob).

    Encoder: three conv k4 s2 p1 + ReLU (R -> R/8); FC to the bottleneck (+ dropout);
    FC back to ``decoder_channels[0] x (R/8)^3``; three transposed convs k4 s2 p1 (R/8 -> R).
    ``forward`` returns logits (use ``BCEWithLogitsLoss``); ``probabilities`` the sigmoid.
    """

    def __init__(self, config: CompletionNetConfig = CompletionNetConfig(),
                 resolution: int = 40) -> None:
        super().__init__()
        if resolution % 8:
            raise CompletionInputError(f"resolution must be a multiple of 8, got {resolution}")
        self.config, self.resolution = config, resolution
        self.coarse = resolution // 8
        e, d = config.encoder_channels, config.decoder_channels
        cells = self.coarse**3
        self.encoder = nn.Sequential(
            nn.Conv3d(1, e[0], 4, 2, 1), nn.ReLU(inplace=True),
            nn.Conv3d(e[0], e[1], 4, 2, 1), nn.ReLU(inplace=True),
            nn.Conv3d(e[1], e[2], 4, 2, 1), nn.ReLU(inplace=True), nn.Flatten(),
            nn.Linear(e[2] * cells, config.bottleneck), nn.ReLU(inplace=True),
            nn.Dropout(config.dropout))
        self.expand = nn.Sequential(nn.Linear(config.bottleneck, d[0] * cells),
                                    nn.ReLU(inplace=True))
        self.decoder = nn.Sequential(
            nn.ConvTranspose3d(d[0], d[1], 4, 2, 1), nn.ReLU(inplace=True),
            nn.ConvTranspose3d(d[1], d[2], 4, 2, 1), nn.ReLU(inplace=True),
            nn.ConvTranspose3d(d[2], 1, 4, 2, 1))

    def forward(self, occupancy: torch.Tensor) -> torch.Tensor:
        r = self.resolution
        if occupancy.ndim != 5 or tuple(occupancy.shape[1:]) != (1, r, r, r):
            raise CompletionInputError(
                f"expected (B, 1, {r}, {r}, {r}) occupancy, got {tuple(occupancy.shape)}")
        code = self.encoder(occupancy)
        coarse = self.expand(code).view(-1, self.config.decoder_channels[0], *(self.coarse,) * 3)
        return self.decoder(coarse)

    def probabilities(self, occupancy: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.forward(occupancy))
