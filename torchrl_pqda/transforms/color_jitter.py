"""Batched per-sample colour jitter in plain torch (no torchvision): FBDA's ``Color(.)`` (eq. 3).

Two implementations of the same jitter (random brightness, contrast, saturation, hue; ranges as in torchvision's
``ColorJitter``), one set of parameters per sample, shared by that sample's stacked frames:

- :func:`color_jitter_matrix` (the default, fast): brightness, saturation and hue are *one per-sample 3x3 colour
  matrix* in RGB (scale by brightness, then in YIQ space scale the chroma plane I, Q by saturation and rotate it
  by the hue angle), and contrast (a blend toward the frame's mean grey) is an offset, so the whole jitter is one
  batched affine map ``A x + t``: one pass over the pixels. Brightness, saturation and contrast are the same maps
  as torchvision's (saturation: the YIQ luma Y is torchvision's greyscale, so keeping Y and scaling I, Q is exactly
  ``s * x + (1 - s) * grey``); the hue rotation in YIQ *approximates* torchvision's HSV hue shift (same turn for
  the same ``hue`` fraction, but it keeps luma where HSV keeps value), and there is no clamp between the steps.
- :func:`color_jitter_hsv` (exact, slow): torchvision's definitions in a fixed order (brightness, contrast,
  saturation, hue through an RGB -> HSV -> RGB round trip), clamping after each step. Many passes over the data;
  kept for comparison (``recipes/preview_augment.py`` shows the two side by side, ``bench/augment_speed.py``
  times them).

The paper does not give the jitter ranges; :data:`DEFAULT_JITTER` is our choice (see its comment).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal, NamedTuple

import torch

__all__ = [
    "DEFAULT_JITTER",
    "JitterParams",
    "color_jitter",
    "color_jitter_hsv",
    "color_jitter_matrix",
    "jitter_matrix",
    "jitter_range",
    "sample_jitter_params",
]

# Our choice, the paper leaves the ranges open: torchvision-style factors in [1 - x, 1 + x] for brightness,
# contrast and saturation at 0.4 (the common ColorJitter(0.4, 0.4, 0.4) of SimCLR / SODA-style pipelines), and the
# full hue circle (0.5 = +-180 degrees) because the test-time colour shifts (DMC-GB color_hard, CVDMC) recolour the
# agent to any hue.
DEFAULT_JITTER = {"brightness": 0.4, "contrast": 0.4, "saturation": 0.4, "hue": 0.5}

# RGB -> YIQ (FCC NTSC). Row 0 is the ITU-R 601 luma that torchvision uses for greyscale.
_RGB2YIQ = torch.tensor(
    [[0.299, 0.587, 0.114], [0.595716, -0.274453, -0.321263], [0.211456, -0.522591, 0.311135]],
    dtype=torch.float64,
)
_YIQ2RGB = torch.linalg.inv(_RGB2YIQ)
_LUMA = _RGB2YIQ[0]


class JitterParams(NamedTuple):
    """Per-sample jitter parameters, each a float tensor ``[n]`` (factors, and hue as a fraction of a turn)."""

    brightness: torch.Tensor
    contrast: torch.Tensor
    saturation: torch.Tensor
    hue: torch.Tensor

    def to(self, device: torch.device | str) -> JitterParams:
        return JitterParams(*(p.to(device) for p in self))


def jitter_range(
    value: float | Sequence[float], name: str, center: float = 1.0, bound: tuple[float, float] = (0.0, math.inf)
) -> tuple[float, float]:
    """torchvision's range convention: ``x`` means ``[center - x, center + x]`` (a factor's low end clipped at 0), or ``(lo, hi)``.

    Raises:
        ValueError: a negative ``x``, ``lo > hi``, or a range outside ``bound`` (the message names ``name``).

    Examples:
        >>> jitter_range(0.4, "brightness")
        (0.6, 1.4)
        >>> jitter_range(0.1, "hue", center=0.0, bound=(-0.5, 0.5))
        (-0.1, 0.1)
    """
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if value < 0:
            raise ValueError(f"{name}: a single value must be >= 0, got {value!r}")
        lo, hi = center - value, center + value
        if bound[0] == 0.0:  # factors: torchvision clips 1 - x at 0; hue ranges beyond +-0.5 are an error
            lo = max(lo, 0.0)
    else:
        try:
            lo, hi = (float(v) for v in value)  # type: ignore[union-attr]
        except (TypeError, ValueError):
            raise ValueError(f"{name}: expected a float or a (min, max) pair, got {value!r}") from None
    if not (bound[0] <= lo <= hi <= bound[1]):
        raise ValueError(f"{name}: range {(lo, hi)!r} must satisfy {bound[0]} <= min <= max <= {bound[1]}")
    return (round(lo, 12), round(hi, 12))


def sample_jitter_params(
    n: int,
    brightness: tuple[float, float],
    contrast: tuple[float, float],
    saturation: tuple[float, float],
    hue: tuple[float, float],
    generator: torch.Generator | None = None,
) -> JitterParams:
    """Draws ``n`` independent parameter sets uniformly in the given ``(lo, hi)`` ranges (CPU, float32).

    Examples:
        >>> p = sample_jitter_params(4, (0.6, 1.4), (1, 1), (1, 1), (0, 0), torch.Generator().manual_seed(0))
        >>> p.brightness.shape, bool((p.contrast == 1).all())
        (torch.Size([4]), True)
    """
    u = torch.rand(4, n, generator=generator)

    def scale(r: tuple[float, float], row: torch.Tensor) -> torch.Tensor:
        return r[0] + (r[1] - r[0]) * row

    return JitterParams(scale(brightness, u[0]), scale(contrast, u[1]), scale(saturation, u[2]), scale(hue, u[3]))


def jitter_matrix(brightness: torch.Tensor, saturation: torch.Tensor, hue: torch.Tensor) -> torch.Tensor:
    """Per-sample RGB colour matrices ``[n, 3, 3]``: ``brightness * YIQ^-1 @ rot(hue) @ diag(1, s, s) @ YIQ``.

    Examples:
        >>> one = torch.ones(1)
        >>> torch.allclose(jitter_matrix(one, one, torch.zeros(1)), torch.eye(3)[None], atol=1e-6)
        True
    """
    n = brightness.shape[0]
    theta = 2 * math.pi * hue.double()
    # Sign chosen so that a positive hue turns red toward yellow/green, as HSV's hue does (checked in the tests).
    cos, sin = torch.cos(theta) * saturation.double(), -torch.sin(theta) * saturation.double()
    chroma = torch.zeros(n, 3, 3, dtype=torch.float64)
    chroma[:, 0, 0] = 1.0
    chroma[:, 1, 1] = cos
    chroma[:, 1, 2] = -sin
    chroma[:, 2, 1] = sin
    chroma[:, 2, 2] = cos
    m = _YIQ2RGB @ chroma @ _RGB2YIQ
    return (m * brightness.double()[:, None, None]).float()


def color_jitter_matrix(
    frames: torch.Tensor, params: JitterParams, out_dtype: torch.dtype = torch.float32
) -> torch.Tensor:
    """Fast jitter: one per-sample affine colour map (see the module docstring for what it approximates).

    Args:
        frames: uint8 or float (0-255) ``[n, k, 3, H, W]``: ``n`` samples of ``k`` stacked RGB frames.
        params: ``n`` parameter sets (shared by a sample's ``k`` frames).
        out_dtype: ``torch.float32`` (values in ``[0, 255]``, not rounded) or ``torch.uint8`` (rounded; the
            rounding is folded into the affine offset, so it costs no extra pass).

    Returns:
        ``[n, k, 3, H, W]`` of ``out_dtype``.

    Examples:
        >>> x = torch.randint(0, 256, (2, 3, 3, 8, 8), dtype=torch.uint8)
        >>> p = JitterParams(torch.ones(2), torch.ones(2), torch.ones(2), torch.zeros(2))
        >>> torch.allclose(color_jitter_matrix(x, p), x.float(), atol=1e-3)
        True
    """
    n, k, _, h, w = frames.shape
    dev = frames.device
    x = frames.reshape(n, k, 3, h * w).float()
    m = jitter_matrix(params.brightness, params.saturation, params.hue).to(dev)  # [n, 3, 3]
    con = params.contrast.to(dev).float()[:, None, None]  # [n, 1, 1]
    # contrast blends toward the mean grey of the (brightness/saturation/hue-adjusted) frame; the mean of a linear
    # map is the map of the mean, so it costs one reduction of x, and the blend folds into the matrix + an offset
    mean_rgb = x.mean(-1, keepdim=True)  # [n, k, 3, 1]
    luma_m = _LUMA.float().to(dev) @ m  # [n, 3]: the grey of M x is luma_m . x
    grey = (luma_m[:, None, :, None] * mean_rgb).sum(-2, keepdim=True)  # [n, k, 1, 1]
    a = (con * m)[:, None]  # [n, 1, 3, 3]
    t = (1 - con)[:, None] * grey  # [n, k, 1, 1]
    if out_dtype == torch.uint8:
        # round-to-nearest = truncate(v + 0.5) once v is clamped to [0, 255]
        out = torch.matmul(a, x).add_(t + 0.5).clamp_(0, 255.5).to(torch.uint8)
    elif out_dtype == torch.float32:
        out = torch.matmul(a, x).add_(t).clamp_(0, 255)
    else:
        raise ValueError(f"out_dtype must be torch.float32 or torch.uint8, got {out_dtype}")
    return out.view(n, k, 3, h, w)


def _rgb_to_hsv(rgb: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    # torchvision's _rgb2hsv on [..., 3, H, W] in [0, 1]
    r, g, b = rgb.unbind(-3)
    maxc, _ = rgb.max(-3)
    minc, _ = rgb.min(-3)
    eqc = maxc == minc
    cr = maxc - minc
    ones = torch.ones_like(maxc)
    s = cr / torch.where(eqc, ones, maxc)
    cr_divisor = torch.where(eqc, ones, cr)
    rc, gc, bc = (maxc - r) / cr_divisor, (maxc - g) / cr_divisor, (maxc - b) / cr_divisor
    hr = (maxc == r) * (bc - gc)
    hg = ((maxc == g) & (maxc != r)) * (2.0 + rc - bc)
    hb = ((maxc != g) & (maxc != r)) * (4.0 + gc - rc)
    h = torch.fmod((hr + hg + hb) / 6.0 + 1.0, 1.0)
    return h, s, maxc


def _hsv_to_rgb(h: torch.Tensor, s: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    # torchvision's _hsv2rgb
    i = torch.floor(h * 6.0)
    f = h * 6.0 - i
    i = i.to(torch.int32) % 6
    p = (v * (1.0 - s)).clamp(0.0, 1.0)
    q = (v * (1.0 - s * f)).clamp(0.0, 1.0)
    t = (v * (1.0 - s * (1.0 - f))).clamp(0.0, 1.0)
    mask = i.unsqueeze(-3) == torch.arange(6, device=i.device).view(-1, 1, 1)
    a1 = torch.stack((v, q, p, p, t, v), dim=-3)
    a2 = torch.stack((t, v, v, q, p, p), dim=-3)
    a3 = torch.stack((p, p, t, v, v, q), dim=-3)
    a4 = torch.stack((a1, a2, a3), dim=-4)
    return torch.einsum("...ijk, ...xijk -> ...xjk", mask.to(v.dtype), a4)


def color_jitter_hsv(frames: torch.Tensor, params: JitterParams) -> torch.Tensor:
    """Exact jitter: torchvision's brightness, contrast, saturation, hue (in that order, clamped after each).

    Slow (an RGB -> HSV -> RGB round trip is many passes over the data); for comparison with
    :func:`color_jitter_matrix`. Same arguments and return as :func:`color_jitter_matrix`.

    Examples:
        >>> x = torch.randint(0, 256, (2, 3, 3, 8, 8), dtype=torch.uint8)
        >>> p = JitterParams(torch.ones(2), torch.ones(2), torch.ones(2), torch.zeros(2))
        >>> torch.allclose(color_jitter_hsv(x, p), x.float(), atol=1e-3)
        True
    """
    n = frames.shape[0]
    dev = frames.device
    p = params.to(dev)
    shape = (n, 1, 1, 1, 1)
    luma = _LUMA.float().to(dev).view(1, 1, 3, 1, 1)
    x = frames.float() / 255.0
    x = (x * p.brightness.view(shape)).clamp_(0, 1)
    grey_mean = (x * luma).sum(-3, keepdim=True).mean((-2, -1), keepdim=True)
    con = p.contrast.view(shape)
    x = (con * x + (1 - con) * grey_mean).clamp_(0, 1)
    sat = p.saturation.view(shape)
    x = (sat * x + (1 - sat) * (x * luma).sum(-3, keepdim=True)).clamp_(0, 1)
    hh, ss, vv = _rgb_to_hsv(x)
    hh = torch.remainder(hh + p.hue.view(n, 1, 1, 1), 1.0)
    x = _hsv_to_rgb(hh, ss, vv)
    return (x * 255.0).clamp_(0, 255)


def color_jitter(
    frames: torch.Tensor, params: JitterParams, mode: Literal["matrix", "hsv"] = "matrix", out_dtype: torch.dtype = torch.float32
) -> torch.Tensor:
    """Dispatches to :func:`color_jitter_matrix` (``mode="matrix"``) or :func:`color_jitter_hsv` (``"hsv"``).

    ``out_dtype``: ``torch.float32`` (0-255, unrounded) or ``torch.uint8`` (rounded).

    Examples:
        >>> x = torch.zeros(1, 3, 3, 4, 4, dtype=torch.uint8)
        >>> p = JitterParams(torch.ones(1), torch.ones(1), torch.ones(1), torch.zeros(1))
        >>> color_jitter(x, p, "hsv").shape
        torch.Size([1, 3, 3, 4, 4])
    """
    if mode == "matrix":
        return color_jitter_matrix(frames, params, out_dtype)
    if mode == "hsv":
        out = color_jitter_hsv(frames, params)
        return out.round_().to(torch.uint8) if out_dtype == torch.uint8 else out
    raise ValueError(f"jitter mode must be 'matrix' or 'hsv', got {mode!r}")
