"""Attribution augmentation (SGQN / SMG): keep what the mask marks, fill the rest with a natural image."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_pqda.data.background_source import BackgroundSource
from torchrl_pqda.data.backgrounds import BackgroundSpec, LazyBackground
from torchrl_pqda.transforms.sampling import SamplingTransform, check_uint8_frames

__all__ = ["AttributionAugmentation"]


class AttributionAugmentation(SamplingTransform):
    r"""``s~ = s * M + b * (1 - M)`` with ``b`` a natural image; writes ``s~`` and ``b``.

    The reference is ``attribution_augmentation`` in SMG's (and SGQN's) ``augmentations.py``: ``s_plus = x * mask``,
    ``s_tilde = s_plus + 255 * img * (1 - mask)``, ``s_minus = 255 * img``. SMG feeds it its *learned* soft mask (a
    sigmoid, never thresholded) and trains its background model to recover ``b`` from ``s~``; with a binary mask
    (the GMM mask cached in the buffer) it is a background replacement. As in the reference, one image is drawn
    per sample and used for all of its stacked frames (a video source gives consecutive frames instead).

    It runs on a sampled batch: in a replay buffer when the mask is stored there, or called by the agent in
    its update when the mask comes from a network (SMG's learned mask is computed on each sampled batch).

    Args:
        background: the natural images: a :class:`~torchrl_pqda.data.BackgroundSource`, or a value for
            :func:`~torchrl_pqda.data.make_background` (``"skimage"``, an image or video folder; built at the
            first batch's frame size).
        in_keys: ``[pixels, mask]``: uint8 ``[*B, 3k, H, W]`` frames (frame-major) and the mask ``[*B, k, H, W]``,
            float in ``[0, 1]`` (soft) or uint8 / bool (any non-zero value is foreground).
        out_keys: ``[augmented, background]``, both uint8 ``[*B, 3k, H, W]``. The augmented frames are rounded
            to uint8 (the reference keeps floats: at most half a grey level apart).
        pool_size: pool size when ``background`` is built from a config value.
        seed: seed of the transform's generator.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> aug = AttributionAugmentation("skimage", pool_size=8, seed=0)
        >>> td = TensorDict(pixels=torch.full((2, 9, 84, 84), 7, dtype=torch.uint8),
        ...                 mask=torch.ones(2, 3, 84, 84), batch_size=[2])
        >>> out = aug(td)
        >>> bool((out["pixels_attrib"] == 7).all()), out["background"].shape  # all foreground: nothing replaced
        (True, torch.Size([2, 9, 84, 84]))
    """

    def __init__(
        self,
        background: BackgroundSpec = "skimage",
        in_keys: Sequence[NestedKey] = ("pixels", "mask"),
        out_keys: Sequence[NestedKey] = ("pixels_attrib", "background"),
        pool_size: int = 1024,
        seed: int | None = None,
    ) -> None:
        if background is None:
            raise ValueError("AttributionAugmentation needs a background source, got None")
        if len(in_keys) != 2 or len(out_keys) != 2:
            raise ValueError(
                f"AttributionAugmentation reads [pixels, mask] and writes [augmented, background]; got in_keys="
                f"{list(in_keys)} and out_keys={list(out_keys)}."
            )
        if set(out_keys) & set(in_keys):
            raise ValueError(f"out_keys {list(out_keys)} must differ from in_keys {list(in_keys)}: the inputs are kept.")
        super().__init__(in_keys=in_keys, out_keys=out_keys, seed=seed)
        self._background = LazyBackground(background, pool_size=pool_size, seed=0 if seed is None else seed)

    @property
    def background(self) -> BackgroundSource | None:
        """The background source (``None`` before the first batch when built from a config value)."""
        return self._background.source

    def _augment(self, tensordict: TensorDictBase) -> TensorDictBase:
        pixels_key, mask_key = self.in_keys
        pixels = check_uint8_frames(tensordict.get(pixels_key), pixels_key, multiple_of=3)
        mask = tensordict.get(mask_key)
        *lead, c, h, w = pixels.shape
        k = c // 3
        if not isinstance(mask, torch.Tensor) or tuple(mask.shape) != (*lead, k, h, w):
            desc = tuple(mask.shape) if isinstance(mask, torch.Tensor) else type(mask).__name__
            raise ValueError(
                f"{mask_key!r}: expected a mask of shape {(*lead, k, h, w)} (one channel per stacked frame of "
                f"{pixels_key!r}, shape {tuple(pixels.shape)}), got {desc}."
            )
        if mask.dtype in (torch.uint8, torch.bool):
            weight = (mask != 0).to(torch.float32)
        elif mask.is_floating_point():
            lo, hi = float(mask.min()), float(mask.max())
            if lo < 0.0 or hi > 1.0:
                raise ValueError(f"{mask_key!r}: a float mask must lie in [0, 1], got values in [{lo}, {hi}].")
            weight = mask.detach().to(torch.float32)
        else:
            raise TypeError(f"{mask_key!r}: expected a float (soft), uint8 or bool mask, got dtype {mask.dtype}.")
        n = pixels[..., 0, 0, 0].numel()
        source = self._background.get((h, w))
        idx = self._draw(lambda g: source.sample_indices(n, k, g))
        image = source.take(idx, (h, w), pixels.device).reshape(n, k, 3, h, w)
        weight = weight.reshape(n, k, 1, h, w)
        # s~ = s * M + b * (1 - M), as torch.lerp(b, s, M)
        out = torch.lerp(image.float(), pixels.reshape(n, k, 3, h, w).float(), weight)
        tensordict.set(self.out_keys[0], out.add_(0.5).to(torch.uint8).reshape(pixels.shape))
        tensordict.set(self.out_keys[1], image.reshape(pixels.shape))
        return tensordict
