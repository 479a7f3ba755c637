"""Pick one of several augmented views of a batch at random (SMG's ``consistency_aug``)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_pqda.transforms.sampling import SamplingTransform

__all__ = ["RandomViewChoice"]


class RandomViewChoice(SamplingTransform):
    """Writes ``out_keys[0]`` as one of ``in_keys``, drawn once per batch with probabilities ``probs``.

    SMG (``src/algorithms/smg.py``, ``consistency_aug``) draws ``random.randint(0, 3)`` per update: the attribution
    augmentation with probability 1/4, a random overlay otherwise; its Q-consistency and foreground-consistency
    losses both read the chosen view. One draw per batch, as there (not per sample). The chosen tensor is
    written as is (no copy).

    Args:
        in_keys: the candidate views (same shape and dtype).
        out_keys: one key, where the chosen view goes.
        probs: one probability per candidate (non-negative, summing to 1); ``None`` is uniform.
        seed: seed of the transform's generator.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> td = TensorDict(a=torch.zeros(2), b=torch.ones(2), batch_size=[2])
        >>> choice = RandomViewChoice(["a", "b"], ["view"], probs=[0.0, 1.0], seed=0)
        >>> choice(td)["view"].tolist()
        [1.0, 1.0]
    """

    def __init__(
        self,
        in_keys: Sequence[NestedKey],
        out_keys: Sequence[NestedKey] = ("pixels_aug",),
        probs: Sequence[float] | None = None,
        seed: int | None = None,
    ) -> None:
        in_keys, out_keys = list(in_keys), list(out_keys)
        if len(in_keys) < 1 or len(out_keys) != 1:
            raise ValueError(f"RandomViewChoice needs >= 1 in_keys and exactly 1 out_key, got {in_keys} and {out_keys}.")
        if out_keys[0] in in_keys:
            raise ValueError(f"out_key {out_keys[0]!r} must differ from the candidate views {in_keys}.")
        probs = [1.0 / len(in_keys)] * len(in_keys) if probs is None else [float(p) for p in probs]
        if len(probs) != len(in_keys) or min(probs) < 0 or abs(sum(probs) - 1.0) > 1e-6:
            raise ValueError(
                f"probs must hold one non-negative probability per view ({len(in_keys)}) summing to 1, got {probs}."
            )
        super().__init__(in_keys=in_keys, out_keys=out_keys, seed=seed)
        self.probs = probs
        self._cdf = torch.tensor(probs, dtype=torch.float64).cumsum(0)

    def choose(self) -> int:
        """Draws the index of the view for the next batch."""
        u = float(self._draw(lambda g: torch.rand((), generator=g, dtype=torch.float64)))
        return min(int(torch.searchsorted(self._cdf, u, right=True)), len(self.probs) - 1)

    def _augment(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict.set(self.out_keys[0], tensordict.get(self.in_keys[self.choose()]))

    def extra_repr(self) -> str:
        return f"in_keys={self.in_keys}, out_keys={self.out_keys}, probs={self.probs}"
