"""The pixel encoder shared by the actor and the critic (SAC-AE / DrQ / DMControl-GB design)."""

from __future__ import annotations

import torch
from torch import nn


class PixelEncoder(nn.Module):
    """Conv encoder: 3x3 convs with 32 filters (first stride 2, then stride 1) -> linear -> LayerNorm -> tanh.

    The input is the uint8 frame stack straight from the replay buffer; the scaling to ``[-0.5, 0.5]`` happens
    here (DrQ's convention), so stored and sampled frames stay uint8.

    Args:
        in_channels: channels of the stacked frames (``3 * frame_stack``).
        image_size: height and width of the (square) frames.
        num_layers: number of conv layers: 4 as in SAC-AE/DrQ (the default), 11 as in DMControl-GB.
        num_filters: filters per conv layer.
        feature_dim: size of the output feature.

    Examples:
        >>> import torch
        >>> enc = PixelEncoder(in_channels=9, image_size=84)
        >>> enc(torch.zeros(2, 9, 84, 84, dtype=torch.uint8)).shape
        torch.Size([2, 50])
    """

    def __init__(
        self,
        in_channels: int = 9,
        image_size: int = 84,
        num_layers: int = 4,
        num_filters: int = 32,
        feature_dim: int = 50,
    ) -> None:
        super().__init__()
        if num_layers < 1:
            raise ValueError(f"num_layers must be >= 1, got {num_layers}.")
        out_size = (image_size - 3) // 2 + 1 - 2 * (num_layers - 1)
        if out_size < 1:
            raise ValueError(f"{num_layers} conv layers do not fit a {image_size}x{image_size} image.")
        layers: list[nn.Module] = [nn.Conv2d(in_channels, num_filters, 3, stride=2), nn.ReLU()]
        for _ in range(num_layers - 1):
            layers += [nn.Conv2d(num_filters, num_filters, 3, stride=1), nn.ReLU()]
        self.convs = nn.Sequential(*layers, nn.Flatten())
        self.head = nn.Sequential(
            nn.Linear(num_filters * out_size * out_size, feature_dim), nn.LayerNorm(feature_dim), nn.Tanh()
        )
        self.in_channels = in_channels
        self.feature_dim = feature_dim

    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        if pixels.shape[-3] != self.in_channels:
            raise ValueError(
                f"PixelEncoder expects {self.in_channels} channels at dim -3, got shape {tuple(pixels.shape)}."
            )
        batch = pixels.shape[:-3]
        x = pixels.reshape(-1, *pixels.shape[-3:]).float() / 255.0 - 0.5
        return self.head(self.convs(x)).reshape(*batch, self.feature_dim)
