"""FBDA's two halves, the paper's ablations (Table 5), as replay-buffer transforms.

- :class:`BackgroundReplace` (SGQN-style, "background-only aug"): keep the masked foreground, replace the rest
  by a natural image / video frame.
- :class:`ForegroundJitter` ("foreground-only aug"): colour-jitter the masked foreground, keep the background.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

from tensordict.utils import NestedKey

from torchrl_pqda.data.background_source import BackgroundSource, Motion
from torchrl_pqda.transforms.color_jitter import DEFAULT_JITTER
from torchrl_pqda.transforms.fbda import FBDATransform

__all__ = ["BackgroundReplace", "ForegroundJitter"]


class BackgroundReplace(FBDATransform):
    """Background-only augmentation (SGQN-style; the paper's "background-only aug" ablation, Table 5).

    Keeps the masked foreground as it is and replaces the background (``mask == 0``) by a natural image or video
    frame: :class:`~torchrl_pqda.transforms.fbda.FBDATransform` without the colour jitter.

    Args:
        in_keys: the uint8 ``[*B, 3k, H, W]`` frames and the uint8 ``[*B, k, H, W]`` masks (1 = foreground).
            Defaults to ``["pixels", "mask"]``.
        out_keys: where the result goes, one key. Defaults to ``["pixels_aug"]``.
        background: a background source or a value for ``make_background`` (default ``"skimage"``).
        pool_size: pool size when ``background`` is built from a config value.
        motion: how the background moves across the stacked frames, as for ``FBDATransform``.
        seed: seed of the transform's generator.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_pqda.data.backgrounds import default_background
        >>> td = TensorDict(
        ...     pixels=torch.randint(0, 256, (2, 9, 84, 84), dtype=torch.uint8),
        ...     mask=torch.ones(2, 3, 84, 84, dtype=torch.uint8),
        ...     batch_size=[2],
        ... )
        >>> out = BackgroundReplace(background=default_background(pool_size=8), seed=0)(td)
        >>> bool((out["pixels_aug"] == out["pixels"]).all())  # all foreground: nothing replaced
        True
    """

    def __init__(
        self,
        in_keys: Sequence[NestedKey] | None = None,
        out_keys: Sequence[NestedKey] | None = None,
        background: BackgroundSource | str | os.PathLike = "skimage",
        pool_size: int = 1024,
        motion: Motion | None = None,
        seed: int | None = None,
    ) -> None:
        if background is None:
            raise ValueError("BackgroundReplace needs a background source, got None")
        super().__init__(
            in_keys=in_keys,
            out_keys=out_keys,
            background=background,
            jitter="none",
            pool_size=pool_size,
            motion=motion,
            seed=seed,
        )


class ForegroundJitter(FBDATransform):
    """Foreground-only colour jitter (ablation): jitter the masked foreground, keep the original background.

    :class:`~torchrl_pqda.transforms.fbda.FBDATransform` with ``background=None``; same jitter ranges and
    ``jitter`` modes.

    Args:
        in_keys: the uint8 ``[*B, 3k, H, W]`` frames and the uint8 ``[*B, k, H, W]`` masks (1 = foreground).
            Defaults to ``["pixels", "mask"]``.
        out_keys: where the result goes, one key. Defaults to ``["pixels_aug"]``.
        brightness: see ``FBDATransform``.
        contrast: see ``FBDATransform``.
        saturation: see ``FBDATransform``.
        hue: see ``FBDATransform``.
        jitter: ``"matrix"`` (fast, approximate hue) or ``"hsv"`` (exact).
        seed: seed of the transform's generator.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> td = TensorDict(
        ...     pixels=torch.randint(0, 256, (2, 9, 84, 84), dtype=torch.uint8),
        ...     mask=torch.zeros(2, 3, 84, 84, dtype=torch.uint8),
        ...     batch_size=[2],
        ... )
        >>> out = ForegroundJitter(seed=0)(td)
        >>> bool((out["pixels_aug"] == out["pixels"]).all())  # no foreground: nothing changes
        True
    """

    def __init__(
        self,
        in_keys: Sequence[NestedKey] | None = None,
        out_keys: Sequence[NestedKey] | None = None,
        brightness: float | Sequence[float] = DEFAULT_JITTER["brightness"],
        contrast: float | Sequence[float] = DEFAULT_JITTER["contrast"],
        saturation: float | Sequence[float] = DEFAULT_JITTER["saturation"],
        hue: float | Sequence[float] = DEFAULT_JITTER["hue"],
        jitter: str = "matrix",
        seed: int | None = None,
    ) -> None:
        if jitter not in ("matrix", "hsv"):
            raise ValueError(f"ForegroundJitter: jitter must be 'matrix' or 'hsv', got {jitter!r}")
        super().__init__(
            in_keys=in_keys,
            out_keys=out_keys,
            background=None,
            brightness=brightness,
            contrast=contrast,
            saturation=saturation,
            hue=hue,
            jitter=jitter,  # type: ignore[arg-type]
            seed=seed,
        )
