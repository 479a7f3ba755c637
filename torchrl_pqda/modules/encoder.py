"""The pixel encoder shared by the actor and the critic (SAC-AE / DrQ / DMControl-GB design)."""

from __future__ import annotations

import torch
from torch import nn

from torchrl_pqda.modules.heads import projection
from torchrl_pqda.precision import PRECISIONS, Precision, autocast, resolve_precision


class PixelEncoder(nn.Module):
    """Conv encoder: 3x3 convs with 32 filters (first stride 2, then stride 1) -> linear -> LayerNorm -> tanh.

    The input is the uint8 frame stack straight from the replay buffer, scaled here to ``pixels / 255 +
    pixel_offset`` (DrQ's ``[-0.5, 0.5]`` by default; DMControl-GB's ``[0, 1]`` with ``pixel_offset=0``), so stored
    and sampled frames stay uint8.

    With ``precision="bf16"`` (or ``"auto"`` on hardware with native bf16) the convs and the projection compute
    in bf16 (:func:`~torchrl_pqda.precision.autocast`, fp32 weights) and the features return to fp32 before the
    LayerNorm, so everything reading them (actor, Q heads, losses) stays fp32. The precision is resolved on the
    device each input lives on (:func:`~torchrl_pqda.precision.resolve_precision`), so ``auto`` follows the
    encoder to another device or machine. ``channels_last`` lays the frames out NHWC before the convs, the
    layout the CPU's (oneDNN) and GPU's conv kernels are fastest in; the output is the same up to rounding.

    Args:
        in_channels: channels of the stacked frames (``3 * frame_stack``).
        image_size: height and width of the (square) frames.
        num_layers: number of conv layers: 4 as in SAC-AE/DrQ (the default), 11 as in DMControl-GB.
        num_filters: filters per conv layer.
        feature_dim: size of the output feature.
        precision: compute precision of the convs and the projection: ``"fp32"``, ``"bf16"`` or ``"auto"``.
        channels_last: run the convs on NHWC frames.
        pixel_offset: added to ``pixels / 255`` (``-0.5``: DrQ / SAC-AE; ``0``: DMControl-GB).
        last_relu: a ReLU after the last conv (DrQ / SAC-AE); DMControl-GB's trunk ends with the conv.

    Examples:
        >>> import torch
        >>> enc = PixelEncoder(in_channels=9, image_size=84)
        >>> enc(torch.zeros(2, 9, 84, 84, dtype=torch.uint8)).shape
        torch.Size([2, 50])
        >>> fast = PixelEncoder(in_channels=9, image_size=84, precision="auto", channels_last=True)
        >>> fast(torch.zeros(2, 9, 84, 84, dtype=torch.uint8)).dtype  # bf16 inside where it pays, fp32 out
        torch.float32
    """

    def __init__(
        self,
        in_channels: int = 9,
        image_size: int = 84,
        num_layers: int = 4,
        num_filters: int = 32,
        feature_dim: int = 50,
        precision: Precision = "fp32",
        channels_last: bool = False,
        pixel_offset: float = -0.5,
        last_relu: bool = True,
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
        self.convs = nn.Sequential(*(layers if last_relu else layers[:-1]), nn.Flatten())
        self.head = projection(num_filters * out_size * out_size, feature_dim)
        self.pixel_offset = float(pixel_offset)
        self.in_channels = in_channels
        self.image_size = image_size
        self.feature_dim = feature_dim
        #: size of the flattened conv features, before the projection head (what :class:`ConvTrunk` returns)
        self.trunk_dim = num_filters * out_size * out_size
        self.set_precision(precision, channels_last)

    def set_precision(self, precision: Precision | None = None, channels_last: bool | None = None) -> PixelEncoder:
        """Set the compute precision and layout (``None`` keeps one); weights stay fp32, only their layout follows.

        A runtime choice, not part of the weights: a checkpoint trained in one precision runs in another.
        """
        if precision is not None:
            if precision not in PRECISIONS:
                raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}.")
            self.precision = precision
            self._dtypes: dict[torch.device, torch.dtype] = {}
        if channels_last is not None:
            self.channels_last = bool(channels_last)
            # NHWC conv weights too: oneDNN then skips a weight reorder per call
            self.convs.to(memory_format=torch.channels_last if channels_last else torch.contiguous_format)
        return self

    @torch.compiler.disable  # reads the CPU's flags once per device: no graph to trace
    def compute_dtype(self, device: torch.device) -> torch.dtype:
        """The dtype the convs compute in on ``device`` (``precision`` resolved there, once per device)."""
        if device not in self._dtypes:
            self._dtypes[device] = resolve_precision(self.precision, device)
        return self._dtypes[device]

    def _scaled(self, pixels: torch.Tensor) -> tuple[torch.Tensor, torch.dtype]:
        """``[*B, C, H, W]`` frames -> ``[N, C, H, W]`` scaled to ``pixels / 255 + pixel_offset`` in the layout, and
        the compute dtype."""
        if pixels.shape[-3] != self.in_channels:
            raise ValueError(
                f"PixelEncoder expects {self.in_channels} channels at dim -3, got shape {tuple(pixels.shape)}."
            )
        x = pixels.reshape(-1, *pixels.shape[-3:])
        if self.channels_last:  # on the uint8 frames, the cheapest copy; elementwise ops keep the layout
            x = x.contiguous(memory_format=torch.channels_last)
        dtype = self.compute_dtype(x.device)
        if dtype == torch.float32:
            return x.float() / 255.0 + self.pixel_offset, dtype
        # uint8 -> bf16 and x - 127.5 (or x - 0) are exact (8 significant bits), so the one rounding is the
        # scaling: the frames autocast would cast, without two fp32 copies of the batch.
        return x.to(dtype, copy=True).add_(255.0 * self.pixel_offset).div_(255.0), dtype

    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        batch = pixels.shape[:-3]
        x, dtype = self._scaled(pixels)
        if dtype == torch.float32:
            return self.head(self.convs(x)).reshape(*batch, self.feature_dim)
        with autocast(dtype, x.device.type):
            h = self.head[0](self.convs(x))  # the projection
        return self.head[1:](h.float()).reshape(*batch, self.feature_dim)

    def trunk_and_features(self, pixels: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The flattened conv features ``[*B, trunk_dim]`` (fp32) and their projection ``[*B, feature_dim]``, from
        one pass of the convs (what an actor with its own projection and the critic read)."""
        batch = pixels.shape[:-3]
        x, dtype = self._scaled(pixels)
        with autocast(dtype, x.device.type):
            conv = self.convs(x)
            h = self.head[0](conv)  # the projection
        features = self.head[1:](h.float()).reshape(*batch, self.feature_dim)
        return conv.float().reshape(*batch, self.trunk_dim), features

    def conv_features(self, pixels: torch.Tensor) -> torch.Tensor:
        """The flattened conv features ``[*B, trunk_dim]`` (fp32), before the projection head."""
        batch = pixels.shape[:-3]
        x, dtype = self._scaled(pixels)
        with autocast(dtype, x.device.type):
            h = self.convs(x)
        return h.float().reshape(*batch, self.trunk_dim)


class ConvTrunk(nn.Module):
    """An encoder's conv trunk as a module of its own (the *same* convs, not a copy): frames -> conv features.

    What a method that shares the critic's convs but not its projection head builds on (SODA's projection
    encoder). Its only submodule is ``encoder.convs``, so its parameters are the trunk's alone; the scaling,
    precision and layout are the encoder's.

    Examples:
        >>> import torch
        >>> enc = PixelEncoder(in_channels=9, image_size=84)
        >>> trunk = ConvTrunk(enc)
        >>> trunk(torch.zeros(2, 9, 84, 84, dtype=torch.uint8)).shape == (2, enc.trunk_dim)
        True
        >>> all(p is q for p, q in zip(trunk.parameters(), enc.convs.parameters()))
        True
    """

    def __init__(self, encoder: PixelEncoder) -> None:
        super().__init__()
        self.convs = encoder.convs
        self.__dict__["encoder"] = encoder  # a reference, not a submodule: its head is not part of the trunk
        self.out_features = encoder.trunk_dim

    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        return self.encoder.conv_features(pixels)
