"""The baseline augmentations of the paper's comparisons, in FBDA's shape (replay-buffer transforms, batched).

- :class:`RandomOverlay` (SODA / SVEA): ``(1 - a) * obs + a * image``, ``a = 0.5``.
- :class:`RandomConv` (DMC-GB's ``random_conv``): a random 3x3 convolution per sample, then a sigmoid.
- :class:`BackgroundReplace` (SGQN-style, ablation "background-only aug"): keep the masked foreground, replace
  the rest by a natural image / video frame.
- :class:`ForegroundJitter` (ablation): colour-jitter the masked foreground, keep the background.

All take TorchRL's ``in_keys`` / ``out_keys`` (default ``["pixels"]`` (+ ``"mask"``) -> ``["pixels_aug"]``),
leave the clean pixels untouched, use one set of random
parameters per sample shared by its stacked frames, and raise when used inside a ``TransformedEnv``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_pqda.data.background_source import BackgroundSource, Motion, check_motion
from torchrl_pqda.data.backgrounds import BackgroundSpec, LazyBackground
from torchrl_pqda.keys import PIXELS, PIXELS_AUG
from torchrl_pqda.transforms._sampling import SamplingTransform, check_uint8_frames, key_list
from torchrl_pqda.transforms.color_jitter import DEFAULT_JITTER
from torchrl_pqda.transforms.fbda import FBDATransform

__all__ = ["BackgroundReplace", "ForegroundJitter", "RandomConv", "RandomOverlay"]


def _frames_in_out(owner: str, in_keys, out_keys) -> tuple[list[NestedKey], list[NestedKey]]:
    """One frames key in, one augmented key out, and not the same one (the clean frames are kept)."""
    in_keys = key_list(in_keys, [PIXELS], owner=owner, name="in_keys", names=("frames",))
    out_keys = key_list(out_keys, [PIXELS_AUG], owner=owner, name="out_keys", names=("augmented frames",))
    if out_keys == in_keys:
        raise ValueError(f"{owner}: out_keys {out_keys} must differ from in_keys {in_keys}: the clean frames are kept")
    return in_keys, out_keys


class RandomOverlay(SamplingTransform):
    """SODA / SVEA random overlay: ``out = (1 - alpha) * obs + alpha * image``, one image per sample.

    As in DMC-GB's ``random_overlay``, one image is drawn per sample and blended into all of its stacked frames
    (``motion="static"``); ``motion`` moves it across the stack as :class:`~torchrl_pqda.transforms.FBDATransform`'s
    background (a video source gives consecutive frames by default).

    Args:
        in_keys: the uint8 ``[*B, 3k, H, W]`` frames, one key. Defaults to ``["pixels"]``.
        out_keys: where the overlaid frames go (uint8, same shape), one key. Defaults to ``["pixels_aug"]``.
        background: a :class:`~torchrl_pqda.data.backgrounds.BackgroundSource` or a value for
            :func:`~torchrl_pqda.data.backgrounds.make_background` (default ``"skimage"``).
        alpha: blend weight of the image, in ``[0, 1]`` (SVEA: 0.5).
        pool_size: pool size when ``background`` is built from a config value.
        motion: how the image moves across the stacked frames (``"static"``, ``"per_frame"``, ``"pan"``,
            ``"video"``; ``None``: the source's own), as for ``FBDATransform``.
        seed: seed of the transform's generator.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_pqda.data.backgrounds import default_background
        >>> td = TensorDict(pixels=torch.zeros(2, 9, 84, 84, dtype=torch.uint8), batch_size=[2])
        >>> out = RandomOverlay(background=default_background(pool_size=8), seed=0)(td)
        >>> out["pixels_aug"].dtype, bool(out["pixels_aug"].max() <= 128)
        (torch.uint8, True)
    """

    def __init__(
        self,
        in_keys: Sequence[NestedKey] | None = None,
        out_keys: Sequence[NestedKey] | None = None,
        background: BackgroundSpec = "skimage",
        alpha: float = 0.5,
        pool_size: int = 1024,
        motion: Motion | None = None,
        seed: int | None = None,
    ) -> None:
        if not isinstance(alpha, (int, float)) or not 0.0 <= alpha <= 1.0:
            raise ValueError(f"alpha must be a float in [0, 1], got {alpha!r}")
        if background is None:
            raise ValueError("RandomOverlay needs a background source, got None")
        in_keys, out_keys = _frames_in_out(type(self).__name__, in_keys, out_keys)
        super().__init__(in_keys=in_keys, out_keys=out_keys, seed=seed)
        self.alpha = float(alpha)
        self.motion = check_motion(motion, type(self).__name__)
        self._background = LazyBackground(background, pool_size=pool_size, seed=0 if seed is None else seed)

    @property
    def background(self) -> BackgroundSource | None:
        return self._background.source

    def _augment(self, tensordict: TensorDictBase) -> TensorDictBase:
        pixels = check_uint8_frames(tensordict.get(self.in_keys[0]), self.in_keys[0], multiple_of=3)
        *_, c, h, w = pixels.shape
        n, k = pixels[..., 0, 0, 0].numel(), c // 3
        source = self._background.get((h, w))
        bg_draw = self._draw(lambda g: source.draw(n, k, g, self.motion))
        img = source.take(bg_draw, (h, w), pixels.device).reshape(n, k, 3, h, w)
        x = pixels.reshape(n, k, 3, h, w)
        out = torch.lerp(x.float(), img.float(), self.alpha).add_(0.5).to(torch.uint8)  # rounded, in [0, 255]
        tensordict.set(self.out_keys[0], out.reshape(pixels.shape))
        return tensordict

    def extra_repr(self) -> str:
        return f"in_keys={self.in_keys}, out_keys={self.out_keys}, alpha={self.alpha}, motion={self.motion!r}"


class RandomConv(SamplingTransform):
    """DMC-GB random convolution (Lee et al. 2020, as in DMC-GB's ``random_conv``), batched.

    Per sample: weights ``W ~ N(0, 1)`` of shape ``[3, 3, 3, 3]`` (RGB -> RGB, 3x3 kernel), applied to each of its
    stacked frames (scaled to ``[0, 1]``, replicate padding 1), then ``sigmoid(.) * 255``. All samples run as one
    grouped convolution. uint8 in, uint8 out.

    Args:
        in_keys: the uint8 ``[*B, 3k, H, W]`` frames, one key. Defaults to ``["pixels"]``.
        out_keys: where the result goes, one key. Defaults to ``["pixels_aug"]``.
        kernel_size: odd kernel size (DMC-GB: 3).
        seed: seed of the transform's generator.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> td = TensorDict(pixels=torch.randint(0, 256, (2, 9, 84, 84), dtype=torch.uint8), batch_size=[2])
        >>> RandomConv(seed=0)(td)["pixels_aug"].shape
        torch.Size([2, 9, 84, 84])
    """

    def __init__(
        self,
        in_keys: Sequence[NestedKey] | None = None,
        out_keys: Sequence[NestedKey] | None = None,
        kernel_size: int = 3,
        seed: int | None = None,
    ) -> None:
        if not isinstance(kernel_size, int) or kernel_size < 1 or kernel_size % 2 == 0:
            raise ValueError(f"kernel_size must be an odd int >= 1, got {kernel_size!r}")
        in_keys, out_keys = _frames_in_out(type(self).__name__, in_keys, out_keys)
        super().__init__(in_keys=in_keys, out_keys=out_keys, seed=seed)
        self.kernel_size = kernel_size

    def _augment(self, tensordict: TensorDictBase) -> TensorDictBase:
        pixels = check_uint8_frames(tensordict.get(self.in_keys[0]), self.in_keys[0], multiple_of=3)
        *_, c, h, w = pixels.shape
        n, k, ks = pixels[..., 0, 0, 0].numel(), c // 3, self.kernel_size
        weights = self._draw(lambda g: torch.randn(n * 3, 3, ks, ks, generator=g)).to(pixels.device)
        # [n, k, 3, H, W] -> [k, n*3, H, W]: each frame index is one "batch" of a grouped conv with n groups
        x = pixels.reshape(n, k, 3, h, w).transpose(0, 1).reshape(k, n * 3, h, w).float().div_(255.0)
        x = F.pad(x, [ks // 2] * 4, mode="replicate")
        y = torch.sigmoid_(F.conv2d(x, weights, groups=n)).mul_(255.0).add_(0.5).to(torch.uint8)
        out = y.view(k, n, 3, h, w).transpose(0, 1).reshape(pixels.shape)
        tensordict.set(self.out_keys[0], out)
        return tensordict

    def extra_repr(self) -> str:
        return f"in_keys={self.in_keys}, out_keys={self.out_keys}, kernel_size={self.kernel_size}"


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
