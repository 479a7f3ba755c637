"""SODA / SVEA's random overlay, ``(1 - a) * obs + a * image`` with ``a = 0.5``, as a replay-buffer transform.

It takes TorchRL's ``in_keys`` / ``out_keys``, leaves the clean pixels untouched, uses one set of random parameters
per sample shared by its stacked frames, and raises when used inside a ``TransformedEnv``.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_pqda.data.background_source import BackgroundSource, Motion, check_motion
from torchrl_pqda.data.backgrounds import BackgroundSpec, LazyBackground
from torchrl_pqda.transforms.sampling import SamplingTransform, check_uint8_frames, frames_in_out

__all__ = ["RandomOverlay"]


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
        in_keys, out_keys = frames_in_out(type(self).__name__, in_keys, out_keys)
        super().__init__(in_keys=in_keys, out_keys=out_keys, seed=seed)
        self.alpha = float(alpha)
        self.motion = check_motion(motion, type(self).__name__)
        self._background = LazyBackground(background, pool_size=pool_size, seed=0 if seed is None else seed,
                                          clips=self.motion == "video")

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
