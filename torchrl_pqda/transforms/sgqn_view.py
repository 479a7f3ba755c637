"""SGQN's masked observation: salient pixels kept, every other pixel set to one random value."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_pqda.keys import ATTRIBUTION_MASK, PIXELS, PIXELS_MASKED
from torchrl_pqda.transforms.sampling import SamplingTransform, check_uint8_frames, key_list

__all__ = ["SGQNMaskedView"]


class SGQNMaskedView(SamplingTransform):
    """The view of SGQN's Q-consistency term (``SGSAC.update_critic`` in SuReLI/SGQN).

    ``out = pixels`` where the mask is 1 and ``out = v`` elsewhere, with one value ``v ~ U(min, max)`` per
    batch, ``min``/``max`` the batch's smallest and largest pixel value (the reference:
    ``masked_obs[mask < 1] = random.uniform(obs.min(), obs.max())``). A frame's mask covers its three RGB
    channels. ``v`` is rounded to the nearest integer so that the view stays uint8 like the others (the
    reference keeps the float; the difference is under half a grey level).

    The mask is read from the batch: SGQN's attribution mask (written in the update by
    :class:`~torchrl_pqda.objectives.attribution.AttributionMask`, ``mask_key="attribution_mask"``) or the GMM
    mask cached in the buffer (``mask_key="mask"``: the paper's SGQN w/ GMM-Mask, Table 5). Called on a batch in
    the update, or as a replay-buffer transform when the mask is a stored one.

    Args:
        in_keys: ``[pixels, mask]``: uint8 ``[*B, 3k, H, W]`` frames and uint8/bool ``[*B, k, H, W]`` masks
            (default ``["pixels", "attribution_mask"]``).
        out_keys: ``[view]`` (default ``["pixels_masked"]``).
        seed: seed of the transform's generator.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> td = TensorDict(pixels=torch.full((2, 9, 8, 8), 200, dtype=torch.uint8),
        ...                 mask=torch.ones(2, 3, 8, 8, dtype=torch.uint8), batch_size=[2])
        >>> td["pixels"][0, 0, 0, 0] = 10
        >>> out = SGQNMaskedView(in_keys=["pixels", "mask"], seed=0)(td)
        >>> bool((out["pixels_masked"] == out["pixels"]).all())  # all salient: nothing replaced
        True
    """

    def __init__(
        self,
        in_keys: Sequence[NestedKey] | None = None,
        out_keys: Sequence[NestedKey] | None = None,
        seed: int | None = None,
    ) -> None:
        owner = type(self).__name__
        in_keys = key_list(in_keys, [PIXELS, ATTRIBUTION_MASK], owner=owner, name="in_keys", names=("frames", "mask"))
        out_keys = key_list(out_keys, [PIXELS_MASKED], owner=owner, name="out_keys", names=("view",))
        if out_keys[0] == in_keys[0]:
            raise ValueError(f"SGQNMaskedView: out_keys {out_keys} must differ from the pixels key: clean frames stay")
        super().__init__(in_keys=in_keys, out_keys=out_keys, seed=seed)

    def _augment(self, tensordict: TensorDictBase) -> TensorDictBase:
        pixels_key, mask_key = self.in_keys
        pixels = check_uint8_frames(tensordict.get(pixels_key), pixels_key, multiple_of=3)
        mask = tensordict.get(mask_key)
        *_, c, h, w = pixels.shape
        if mask.shape != (*pixels.shape[:-3], c // 3, h, w):
            raise ValueError(
                f"SGQNMaskedView: mask {mask_key!r} must be [*B, k, H, W] = {(*pixels.shape[:-3], c // 3, h, w)} "
                f"(one per stacked frame of {pixels_key!r}), got {tuple(mask.shape)}"
            )
        u = self._draw(lambda g: torch.rand((), generator=g))
        lo, hi = pixels.min().float(), pixels.max().float()
        fill = (lo + u.to(pixels.device) * (hi - lo)).round().to(torch.uint8)
        keep = mask.bool().repeat_interleave(3, dim=-3)
        tensordict.set(self.out_keys[0], torch.where(keep, pixels, fill))
        return tensordict
