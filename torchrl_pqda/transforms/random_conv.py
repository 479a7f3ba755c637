"""DMC-GB's ``random_conv``: a random 3x3 convolution per sample, then a sigmoid, as a replay-buffer transform.

It takes TorchRL's ``in_keys`` / ``out_keys``, leaves the clean pixels untouched, uses one set of random parameters
per sample shared by its stacked frames, and raises when used inside a ``TransformedEnv``.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_pqda.transforms.sampling import SamplingTransform, check_uint8_frames, frames_in_out

__all__ = ["RandomConv"]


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
        in_keys, out_keys = frames_in_out(type(self).__name__, in_keys, out_keys)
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
