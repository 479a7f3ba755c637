"""SRM: spectrum random masking (Huang et al. 2022), batched, as a replay-buffer transform."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_pqda.keys import PIXELS
from torchrl_pqda.transforms.sampling import SamplingTransform, check_uint8_frames, key_list

__all__ = ["SpectrumRandomMask", "mask_spectrum", "spectrum_ring"]


def spectrum_ring(h: int, w: int, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """The frequencies SRM zeroes: ``low <= max(|f_y|, |f_x|) < high``, one square ring per row of ``low``.

    Frequencies are in ``torch.fft.fftfreq`` units (cycles per pixel, ``|f| <= 0.5``) and in FFT order (no shift),
    as in SRM's reference ``random_mask_freq_v2``: a band ``|f_y| < high and |f_x| < high`` minus the band
    ``|f_y| < low and |f_x| < low``. The ring depends on ``|f|`` only, so it is symmetric under ``f -> -f`` and
    a masked real image stays real.

    Args:
        h, w: image height and width.
        low, high: ``[n]`` float tensors, the inner and outer edge of each ring.

    Returns:
        bool ``[n, h, w]``, True where the spectrum is zeroed.

    Examples:
        >>> import torch
        >>> ring = spectrum_ring(8, 8, torch.tensor([0.25]), torch.tensor([0.3]))
        >>> ring.shape, int(ring.sum())  # |f| takes the values 0, 1/8, 2/8, 3/8, 4/8: the ring is max|f| = 2/8
        (torch.Size([1, 8, 8]), 16)
    """
    fy = torch.fft.fftfreq(h, device=low.device).abs()
    fx = torch.fft.fftfreq(w, device=low.device).abs()
    chebyshev = torch.maximum(fy[:, None], fx[None, :])  # [h, w]
    return (chebyshev >= low[:, None, None]) & (chebyshev < high[:, None, None])


def mask_spectrum(x: torch.Tensor, ring: torch.Tensor) -> torch.Tensor:
    """Zero ``ring``'s frequencies of every channel of ``x``: ``Re(ifft2(fft2(x) * (1 - ring)))``.

    The reference takes a 3-D FFT over (colour, height, width) of each stacked frame; since the ring does not
    depend on the colour frequency, that equals this 2-D FFT per channel (the colour DFT cancels out). The ring
    is symmetric under ``f -> -f``, so the real FFT's half spectrum carries it (half the work of a full FFT).

    Args:
        x: float ``[n, C, H, W]``.
        ring: bool ``[n, H, W]`` (or ``[1, H, W]``), from :func:`spectrum_ring`.

    Returns:
        float ``[n, C, H, W]``, not clamped (a masked spectrum may leave the input's range).

    Examples:
        >>> import torch
        >>> x = torch.rand(2, 3, 8, 8)
        >>> ring = spectrum_ring(8, 8, torch.tensor([0.0, 0.6]), torch.tensor([0.6, 0.7]))
        >>> y = mask_spectrum(x, ring)  # sample 0: every frequency zeroed; sample 1: none
        >>> bool(y[0].abs().max() < 1e-5), bool(torch.allclose(y[1], x[1], atol=1e-5))
        (True, True)
    """
    h, w = x.shape[-2:]
    spectrum = torch.fft.rfft2(x) * (~ring[..., : w // 2 + 1]).unsqueeze(-3)
    return torch.fft.irfft2(spectrum, s=(h, w))


class SpectrumRandomMask(SamplingTransform):
    """SRM (Huang et al. 2022, "Spectrum Random Masking for Generalization in Image-based RL").

    With probability ``p`` the frames' Fourier spectrum loses a random square ring of frequencies (see
    :func:`spectrum_ring`): its inner edge ``low ~ U(low_range)`` and its width ``~ U(width_range)``, each rounded
    to ``decimals`` decimals, as DinoMini00/SMG's ``random_mask_freq_v2`` draws them (``U(0, 0.5)`` and
    ``U(0, 0.05)``, 2 decimals, ``p = 0.5``). The masked frames are rounded and clamped back to uint8 (the
    reference keeps unclamped floats; this keeps the buffer's dtype and range).

    The reference draws once per *batch*: the whole batch is masked with one ring, or left alone.
    ``per_sample=True`` draws per sample instead. All ``in_keys`` of one instance share the draws.

    SRM augments the current frames the critic and actor read (on top of DrQ's shift), not the next frames: put
    it after :class:`~torchrl_pqda.transforms.random_shift.RandomShift` on ``"pixels"``.

    Args:
        in_keys: uint8 ``[*B, C, H, W]`` keys to mask (default ``["pixels"]``).
        out_keys: where to write (default: in place).
        p: probability of masking (the reference: 0.5).
        low_range: range of the ring's inner edge, in ``[0, 0.5]`` (the reference: ``(0, 0.5)``).
        width_range: range of the ring's width, ``>= 0`` (the reference: ``(0, 0.05)``).
        decimals: rounding of the drawn edges (the reference: 2); ``None`` keeps them unrounded.
        per_sample: one draw per sample instead of one per batch.
        seed: seed of the transform's generator.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> td = TensorDict(pixels=torch.randint(0, 256, (4, 9, 84, 84), dtype=torch.uint8), batch_size=[4])
        >>> out = SpectrumRandomMask(p=1.0, seed=0)(td.clone())
        >>> out["pixels"].dtype, out["pixels"].shape
        (torch.uint8, torch.Size([4, 9, 84, 84]))
    """

    def __init__(
        self,
        in_keys: Sequence[NestedKey] | None = None,
        out_keys: Sequence[NestedKey] | None = None,
        p: float = 0.5,
        low_range: tuple[float, float] = (0.0, 0.5),
        width_range: tuple[float, float] = (0.0, 0.05),
        decimals: int | None = 2,
        per_sample: bool = False,
        seed: int | None = None,
    ) -> None:
        in_keys = key_list(in_keys, [PIXELS], owner="SpectrumRandomMask", name="in_keys")
        out_keys = key_list(out_keys, in_keys, owner="SpectrumRandomMask", name="out_keys")
        if len(out_keys) != len(in_keys):
            raise ValueError(f"SpectrumRandomMask: out_keys {out_keys} must match in_keys {in_keys} one to one")
        if not 0.0 <= p <= 1.0:
            raise ValueError(f"SpectrumRandomMask: p must be in [0, 1], got {p!r}")
        lo, hi = (float(v) for v in low_range)
        if not 0.0 <= lo <= hi <= 0.5:
            raise ValueError(
                f"SpectrumRandomMask: low_range must satisfy 0 <= low <= high <= 0.5 (fftfreq units), got {low_range}"
            )
        w_lo, w_hi = (float(v) for v in width_range)
        if not 0.0 <= w_lo <= w_hi:
            raise ValueError(f"SpectrumRandomMask: width_range must satisfy 0 <= low <= high, got {width_range}")
        if decimals is not None and (not isinstance(decimals, int) or decimals < 0):
            raise ValueError(f"SpectrumRandomMask: decimals must be an int >= 0 or None, got {decimals!r}")
        super().__init__(in_keys=in_keys, out_keys=out_keys, seed=seed)
        self.p, self.low_range, self.width_range = float(p), (lo, hi), (w_lo, w_hi)
        self.decimals, self.per_sample = decimals, bool(per_sample)

    def _round(self, x: torch.Tensor) -> torch.Tensor:
        if self.decimals is None:
            return x
        scale = 10.0**self.decimals
        return torch.round(x * scale) / scale

    def draw(self, n: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(apply, low, high)`` for ``n`` samples (one draw repeated when not ``per_sample``)."""
        u = self._draw(lambda g: torch.rand(n if self.per_sample else 1, 3, generator=g, dtype=torch.float64))
        (lo, hi), (w_lo, w_hi) = self.low_range, self.width_range
        apply = u[:, 0] < self.p
        low = self._round(lo + u[:, 1] * (hi - lo))
        high = low + self._round(w_lo + u[:, 2] * (w_hi - w_lo))
        return apply.expand(n), low.expand(n), high.expand(n)

    def _augment(self, tensordict: TensorDictBase) -> TensorDictBase:
        values = [check_uint8_frames(tensordict.get(k), k) for k in self.in_keys]
        ref = values[0]
        for k, v in zip(self.in_keys, values):
            if v.shape[:-3] != ref.shape[:-3] or v.shape[-2:] != ref.shape[-2:]:
                raise ValueError(
                    f"SpectrumRandomMask: all in_keys share one draw per sample, so they need the same batch and "
                    f"H, W; {self.in_keys[0]!r} is {tuple(ref.shape)} but {k!r} is {tuple(v.shape)}"
                )
        n, (h, w) = ref.shape[:-3].numel(), ref.shape[-2:]
        apply, low, high = self.draw(n)
        rows = apply.nonzero().squeeze(-1)
        ring = spectrum_ring(h, w, low[rows].float(), high[rows].float()).to(ref.device)
        for in_key, out_key, v in zip(self.in_keys, self.out_keys, values):
            flat = v.reshape(n, *v.shape[-3:])
            out = flat if out_key == in_key else flat.clone()
            if len(rows):
                masked = mask_spectrum(flat[rows.to(v.device)].float(), ring)
                out = out.index_copy(0, rows.to(v.device), masked.round_().clamp_(0, 255).to(torch.uint8))
            tensordict.set(out_key, out.view(v.shape))
        return tensordict

    def extra_repr(self) -> str:
        return (
            f"in_keys={self.in_keys}, p={self.p}, low_range={self.low_range}, width_range={self.width_range}, "
            f"decimals={self.decimals}, per_sample={self.per_sample}"
        )
