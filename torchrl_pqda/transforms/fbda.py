"""FBDA: foreground-background decoupled augmentation (paper eq. 3), as a replay-buffer transform."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_pqda.data.background_source import BackgroundSource, Motion, check_motion
from torchrl_pqda.data.backgrounds import BackgroundSpec, LazyBackground
from torchrl_pqda.keys import MASK, PIXELS, PIXELS_AUG
from torchrl_pqda.transforms.color_jitter import (
    DEFAULT_JITTER,
    JitterParams,
    color_jitter,
    jitter_range,
    sample_jitter_params,
)
from torchrl_pqda.transforms.sampling import SamplingTransform, check_uint8_frames, key_list

__all__ = ["FBDATransform"]


def masked_select(mask: torch.Tensor, fg: torch.Tensor, bg: torch.Tensor) -> torch.Tensor:
    """``torch.where(mask, fg, bg)`` for uint8, as ``bg ^ ((fg ^ bg) & 255 * mask)``: bitwise ops on uint8
    vectorise better on CPU than ``torch.where`` (measured in ``results/bench/implementation_choices.md``).
    ``mask`` broadcasts (bool ``[n, k, 1, H, W]``).

    Examples:
        >>> import torch
        >>> m = torch.tensor([True, False])
        >>> masked_select(m, torch.tensor([1, 2], dtype=torch.uint8), torch.tensor([7, 9], dtype=torch.uint8)).tolist()
        [1, 9]
    """
    sel = mask.to(torch.uint8).mul_(255)
    out = torch.bitwise_xor(fg, bg)
    out &= sel
    out ^= bg
    return out


class FBDATransform(SamplingTransform):
    """Foreground-background decoupled augmentation, eq. 3 of the paper, batched over a sampled batch.

    ``out = Color(pixels) * M + b * (1 - M)``: the foreground (``mask != 0``) gets a random colour jitter
    (brightness, contrast, saturation, hue), the background is replaced by a frame ``b`` of a natural image or
    video source. One sample's jitter parameters and background are the same across its ``k`` stacked frames
    (``motion`` sets how the background moves across the stack); every sample draws its own. Writes
    ``out_keys[0]`` and leaves the clean frames untouched (they feed the SAC losses, the augmented ones ``L_PAQC``).

    The default jitter (``jitter="matrix"``) is a fast *approximation* of torchvision's HSV colour jitter:
    brightness, saturation and hue rotation (in YIQ space) form one per-sample 3x3 colour matrix applied as a
    batched matmul, and contrast is folded in as an offset (see :mod:`torchrl_pqda.transforms.color_jitter`).
    ``jitter="hsv"`` runs the exact RGB -> HSV -> RGB definition instead (an order of magnitude slower on CPU:
    ``results/bench/augment_speed.md``).

    Data layout (the replay buffer's): the frames ``in_keys[0]`` uint8 ``[*B, 3k, H, W]`` frame-major
    (``[r0, g0, b0, r1, ...]``), the mask ``in_keys[1]`` uint8 (or bool) ``[*B, k, H, W]``, one channel per
    stacked frame, 1 = foreground (any non-zero value counts). ``out_keys[0]`` gets uint8 ``[*B, 3k, H, W]`` on
    the batch's device. Keys may be nested (``in_keys=[("next", "pixels"), ("next", "mask")]``). A sampling-time
    transform: inside a ``TransformedEnv`` it raises.

    Args:
        in_keys: the clean frames and their foreground masks, in that order. Defaults to ``["pixels", "mask"]``.
        out_keys: where the augmented frames go, one key. Defaults to ``["pixels_aug"]``.
        background: a :class:`~torchrl_pqda.data.backgrounds.BackgroundSource`, or a value for
            :func:`~torchrl_pqda.data.backgrounds.make_background` (``"skimage"``, an image or video folder, a
            video file; built at the first batch's ``H x W``), or ``None`` to keep the original background
            (foreground-only jitter).
        brightness: factor range; ``x`` means ``[max(0, 1 - x), 1 + x]``, or give ``(min, max)``. 0 disables.
        contrast: same convention.
        saturation: same convention.
        hue: shift range in turns; ``x`` means ``[-x, x]`` with ``0 <= x <= 0.5``, or ``(min, max)``.
        jitter: ``"matrix"`` (fast, approximate hue) or ``"hsv"`` (exact, slow), or ``"none"`` to skip the
            foreground jitter (background-only replacement).
        pool_size: pool size when ``background`` is built from a config value.
        motion: how the background moves across a sample's stacked frames: ``"static"`` (one image),
            ``"per_frame"`` (an image per frame, the paper's ``b_t``), ``"pan"`` (one image, panned and zoomed),
            ``"video"`` (consecutive clip frames; a video source), or ``None``: the source's own (``"video"``
            for a video source, else ``"static"``). See :mod:`torchrl_pqda.data.background_source`.
        seed: seed of this transform's generator (see :meth:`set_seed`).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_pqda.data.backgrounds import default_background
        >>> td = TensorDict(
        ...     pixels=torch.randint(0, 256, (4, 9, 84, 84), dtype=torch.uint8),
        ...     mask=torch.randint(0, 2, (4, 3, 84, 84), dtype=torch.uint8),
        ...     batch_size=[4],
        ... )
        >>> fbda = FBDATransform(background=default_background(pool_size=16), seed=0)
        >>> out = fbda(td)
        >>> out["pixels_aug"].dtype, out["pixels_aug"].shape
        (torch.uint8, torch.Size([4, 9, 84, 84]))
        >>> keep_bg = out["mask"].repeat_interleave(3, dim=1) == 0
        >>> bool((out["pixels_aug"] == out["pixels"])[~keep_bg].all())  # the foreground is jittered
        False
    """

    def __init__(
        self,
        in_keys: Sequence[NestedKey] | None = None,
        out_keys: Sequence[NestedKey] | None = None,
        background: BackgroundSpec = "skimage",
        brightness: float | Sequence[float] = DEFAULT_JITTER["brightness"],
        contrast: float | Sequence[float] = DEFAULT_JITTER["contrast"],
        saturation: float | Sequence[float] = DEFAULT_JITTER["saturation"],
        hue: float | Sequence[float] = DEFAULT_JITTER["hue"],
        jitter: Literal["matrix", "hsv", "none"] = "matrix",
        pool_size: int = 1024,
        motion: Motion | None = None,
        seed: int | None = None,
    ) -> None:
        if jitter not in ("matrix", "hsv", "none"):
            raise ValueError(f"jitter must be 'matrix', 'hsv' or 'none', got {jitter!r}")
        owner = type(self).__name__
        in_keys = key_list(in_keys, [PIXELS, MASK], owner=owner, name="in_keys", names=("frames", "mask"))
        out_keys = key_list(out_keys, [PIXELS_AUG], owner=owner, name="out_keys", names=("augmented frames",))
        if out_keys[0] in in_keys:
            raise ValueError(f"{owner}: out_keys {out_keys} must differ from in_keys {in_keys}: the clean frames are kept")
        super().__init__(in_keys=in_keys, out_keys=out_keys, seed=seed)
        self.brightness = jitter_range(brightness, "brightness")
        self.contrast = jitter_range(contrast, "contrast")
        self.saturation = jitter_range(saturation, "saturation")
        self.hue = jitter_range(hue, "hue", center=0.0, bound=(-0.5, 0.5))
        self.jitter = jitter
        self.motion = check_motion(motion, owner)
        self._background = LazyBackground(background, pool_size=pool_size, seed=0 if seed is None else seed,
                                          clips=self.motion == "video")

    @property
    def background(self) -> BackgroundSource | None:
        """The background source (``None`` before the first batch when built from a config value)."""
        return self._background.source

    @property
    def jitters(self) -> bool:
        """Whether the foreground is colour-jittered (``jitter != "none"`` and some range is not the identity)."""
        if self.jitter == "none":
            return False
        return (self.brightness, self.contrast, self.saturation, self.hue) != ((1, 1), (1, 1), (1, 1), (0, 0))

    def _draw_params(self, n: int, g: torch.Generator) -> JitterParams:
        return sample_jitter_params(n, self.brightness, self.contrast, self.saturation, self.hue, g)

    def _augment(self, tensordict: TensorDictBase) -> TensorDictBase:
        pixels_key, mask_key = self.in_keys
        pixels = check_uint8_frames(tensordict.get(pixels_key), pixels_key, multiple_of=3)
        mask = tensordict.get(mask_key)
        if not isinstance(mask, torch.Tensor) or mask.dtype not in (torch.uint8, torch.bool):
            desc = mask.dtype if isinstance(mask, torch.Tensor) else type(mask).__name__
            raise TypeError(f"{mask_key!r}: expected a uint8 (0/1) or bool mask, got {desc}")
        *lead, c, h, w = pixels.shape
        k = c // 3
        if tuple(mask.shape) != (*lead, k, h, w):
            raise ValueError(
                f"{mask_key!r} has shape {tuple(mask.shape)} but {pixels_key!r} has shape "
                f"{tuple(pixels.shape)}: expected a mask of shape {(*lead, k, h, w)} (one channel per stacked RGB frame)"
            )
        n = pixels[..., 0, 0, 0].numel()
        frames = pixels.reshape(n, k, 3, h, w)
        fg_mask = mask.reshape(n, k, 1, h, w) != 0
        source = self._background.get((h, w))

        # one locked draw per batch: jitter parameters, then background indices (prefetch threads share us)
        def draw(g: torch.Generator) -> tuple[JitterParams | None, torch.Tensor | None]:
            params = self._draw_params(n, g) if self.jitters else None
            bg_draw = source.draw(n, k, g, self.motion) if source is not None else None
            return params, bg_draw

        params, bg_draw = self._draw(draw)
        # eq. 3, A_fg: Color(o_t) on the foreground
        if params is not None:
            fg = color_jitter(frames, params, self.jitter, out_dtype=torch.uint8)
        else:
            fg = frames
        # eq. 3, A_bg: b_t ~ D on the background; the sum of the two paths is a select
        bg = source.take(bg_draw, (h, w), pixels.device) if source is not None else frames
        out = masked_select(fg_mask, fg, bg)
        tensordict.set(self.out_keys[0], out.reshape(pixels.shape))
        return tensordict

    def extra_repr(self) -> str:
        return (
            f"in_keys={self.in_keys}, out_keys={self.out_keys}, "
            f"brightness={self.brightness}, contrast={self.contrast}, saturation={self.saturation}, hue={self.hue}, "
            f"jitter={self.jitter!r}, motion={self.motion!r}, background={self._background.source or self._background.spec!r}"
        )
