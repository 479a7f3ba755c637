"""DrQ random shift, batched, as a replay-buffer transform."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_pqda.keys import PIXELS
from torchrl_pqda.transforms.sampling import SamplingTransform, key_list

__all__ = ["RandomShift", "random_shift"]


def random_shift(
    frames: Sequence[torch.Tensor], offsets: torch.Tensor, pad: int
) -> list[torch.Tensor]:
    """Shifts each sample of every tensor in ``frames`` by the same integer ``offsets`` (replicate padding).

    Equivalent to DrQ's "replicate-pad by ``pad`` then crop ``H x W`` at ``(dy, dx)``" but done as one gather
    per tensor, with no padded copy and no float conversion (uint8 stays uint8).

    Args:
        frames: tensors ``[B, C_i, H, W]`` (any dtype, same ``B``, ``H``, ``W``).
        offsets: int64 ``[B, 2]``, ``(dy, dx)`` in ``[0, 2 * pad]``; ``(pad, pad)`` is the identity.
        pad: the padding of the crop.

    Returns:
        the shifted tensors, same shapes and dtypes.

    Examples:
        >>> import torch
        >>> x = torch.arange(16, dtype=torch.uint8).view(1, 1, 4, 4)
        >>> random_shift([x], torch.tensor([[1, 1]]), pad=1)[0].equal(x)
        True
    """
    b, _, h, w = frames[0].shape
    dev = frames[0].device
    offsets = offsets.to(dev)
    rows = (torch.arange(h, device=dev)[None, :] + offsets[:, :1] - pad).clamp_(0, h - 1)  # [B, H]
    cols = (torch.arange(w, device=dev)[None, :] + offsets[:, 1:] - pad).clamp_(0, w - 1)  # [B, W]
    flat_idx = (rows[:, :, None] * w + cols[:, None, :]).view(b, 1, h * w)  # [B, 1, H*W]
    out = []
    for x in frames:
        c = x.shape[1]
        out.append(x.reshape(b, c, h * w).gather(2, flat_idx.expand(b, c, h * w)).view(b, c, h, w))
    return out


class RandomShift(SamplingTransform):
    """DrQ random shift (Kostrikov et al. 2020): replicate-pad by ``pad``, random crop back to ``H x W``.

    Integer offsets, one per sample, drawn from this transform's own generator. **All ``in_keys`` of one
    instance share the same per-sample offsets**, so ``["pixels", "mask"]`` shift together and the mask stays
    aligned with its frames (and the stacked frames of a sample shift together). Use a second instance for
    ``("next", "pixels")`` to shift it independently, as DrQ does.

    Works in place of the keys (``out_keys`` defaults to ``in_keys``) on any dtype (uint8 pixels and masks stay
    uint8), any device, any leading batch shape ``[*B, C, H, W]`` (each leading element is one sample), nested keys.
    A sampling-time transform: inside a ``TransformedEnv`` it raises.

    Args:
        in_keys: keys to shift, all ``[*B, C_i, H, W]`` with the same ``*B, H, W``. Defaults to ``["pixels"]``.
        out_keys: where to write; defaults to ``in_keys`` (in place).
        pad: maximum shift in pixels (DrQ: 4 for 84x84).
        seed: seed of the transform's generator (see :meth:`set_seed`).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> td = TensorDict(
        ...     pixels=torch.randint(0, 256, (8, 9, 84, 84), dtype=torch.uint8),
        ...     mask=torch.randint(0, 2, (8, 3, 84, 84), dtype=torch.uint8),
        ...     batch_size=[8],
        ... )
        >>> out = RandomShift(in_keys=["pixels", "mask"], pad=4, seed=0)(td)
        >>> out["pixels"].dtype, out["pixels"].shape, out["mask"].shape
        (torch.uint8, torch.Size([8, 9, 84, 84]), torch.Size([8, 3, 84, 84]))
    """

    def __init__(
        self,
        in_keys: Sequence[NestedKey] | None = None,
        out_keys: Sequence[NestedKey] | None = None,
        pad: int = 4,
        seed: int | None = None,
    ) -> None:
        in_keys = key_list(in_keys, [PIXELS], owner="RandomShift", name="in_keys")
        out_keys = key_list(out_keys, in_keys, owner="RandomShift", name="out_keys")
        if len(out_keys) != len(in_keys):
            raise ValueError(f"RandomShift: out_keys {out_keys} must match in_keys {in_keys} one to one")
        if not isinstance(pad, int) or isinstance(pad, bool) or pad < 0:
            raise ValueError(f"RandomShift: pad must be an int >= 0, got {pad!r}")
        super().__init__(in_keys=in_keys, out_keys=out_keys, seed=seed)
        self.pad = pad

    def _augment(self, tensordict: TensorDictBase) -> TensorDictBase:
        values = [tensordict.get(k) for k in self.in_keys]
        ref_key, ref = self.in_keys[0], values[0]
        for k, v in zip(self.in_keys, values):
            if not isinstance(v, torch.Tensor) or v.ndim < 3:
                shape = tuple(v.shape) if isinstance(v, torch.Tensor) else type(v).__name__
                raise ValueError(f"RandomShift: {k!r} must be a tensor [*B, C, H, W], got {shape}")
            if v.shape[:-3] != ref.shape[:-3] or v.shape[-2:] != ref.shape[-2:]:
                raise ValueError(
                    f"RandomShift: all in_keys share one shift per sample, so they need the same batch and "
                    f"H, W; {ref_key!r} is {tuple(ref.shape)} but {k!r} is {tuple(v.shape)}"
                )
        if self.pad == 0:
            return tensordict
        lead = ref.shape[:-3]
        n = lead.numel()
        h, w = ref.shape[-2:]
        offsets = self._draw(lambda g: torch.randint(0, 2 * self.pad + 1, (n, 2), generator=g))
        flat = [v.reshape(n, v.shape[-3], h, w) for v in values]
        shifted = random_shift(flat, offsets, self.pad)
        for k, v, s in zip(self.out_keys, values, shifted):
            tensordict.set(k, s.view(v.shape))
        return tensordict

    def extra_repr(self) -> str:
        return f"in_keys={self.in_keys}, pad={self.pad}"
