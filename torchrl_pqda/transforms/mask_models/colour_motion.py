"""MOG2's per-pixel motion cue pooled over a chromaticity histogram (``GMMMaskTransform(method="colour")``)."""

from __future__ import annotations

import cv2
import numpy as np

from torchrl_pqda.transforms.mask_models.mog2 import MOG2Model, MOG2Params

__all__ = ["ColourMotionModel"]


class ColourMotionModel:
    """MOG2's temporal cue pooled over colour.

    The training look of an environment is fixed, so the agent and the background differ by colour, but not
    pixel by pixel: a tracking camera slides the floor, which per-pixel MOG2 (eq. 1-2) reads as foreground,
    and a still agent fades into MOG2's background. Pooled over colours, the errors partly cancel: for each bin
    of a global chromaticity histogram (``r / (r+g+b)``, ``b / (r+g+b)``, so shading and the skybox gradient
    share a bin) the model counts, over every frame it has seen, how often a pixel of that colour was MOG2
    foreground. A pixel is foreground when its colour's motion rate exceeds ``ratio`` times the background's
    rate (the mean rate over the ``bg_share`` of the frame's pixels with the lowest rates) plus ``margin``; a
    3x3 median filter removes specks.

    Nothing is trained and no label is used. This is our extension (the paper uses per-pixel MOG2 only). Its
    limits, measured in ``results/masks/``: chromaticity cannot tell grey from white (the robot tasks), the
    counts never forget, and MOG2's slowing learning rate makes a tracking camera's floor look ever more
    "moving"; :class:`~torchrl_pqda.transforms.mask_models.colour_change.ColourChangeModel` addresses these.

    Examples:
        >>> import numpy as np
        >>> model = ColourMotionModel(MOG2Params())
        >>> frame = np.zeros((32, 32, 3), np.uint8)
        >>> frame[..., 2] = 120  # a blue background
        >>> model.apply(frame).shape
        (32, 32)
    """

    _BINS = 32  # chromaticity bins per axis
    _SCALE = 1.5  # chromaticity in [0, 2/3) fills the bins; more saturated colours share the last bin

    def __init__(self, params: MOG2Params, ratio: float = 3.0, margin: float = 0.03, bg_share: float = 0.7):
        self._mog2 = MOG2Model(params)
        self.ratio, self.margin, self.bg_share = ratio, margin, bg_share
        n = self._BINS * self._BINS
        self._seen = np.zeros(n, np.float32)  # pixels of each colour bin seen
        self._moving = np.zeros(n, np.float32)  # of which MOG2 called foreground

    _LUT: np.ndarray | None = None  # chromaticity bin of every 6-bit-per-channel colour, built once

    @classmethod
    def _lut(cls) -> np.ndarray:
        if cls._LUT is None:
            q = (np.arange(64, dtype=np.float32) * 4 + 2)[:, None, None, None]
            rgb = np.concatenate(np.broadcast_arrays(q, q.transpose(1, 0, 2, 3), q.transpose(2, 1, 0, 3)), -1)
            cls._LUT = cls._chroma(rgb).astype(np.int16).ravel()
        return cls._LUT

    @classmethod
    def _chroma(cls, f: np.ndarray) -> np.ndarray:
        f = f.astype(np.float32) + 1.0
        scale = cls._BINS * cls._SCALE / f.sum(-1)
        r = np.minimum((f[..., 0] * scale).astype(np.int32), cls._BINS - 1)
        b = np.minimum((f[..., -1] * scale).astype(np.int32), cls._BINS - 1)
        return r * cls._BINS + b

    def _chroma_bins(self, frame: np.ndarray) -> np.ndarray:
        q = (frame >> 2).astype(np.int32)  # a table look-up is 5x cheaper than the division per pixel
        return self._lut()[(q[..., 0] << 12) | (q[..., 1] << 6) | q[..., 2]]

    def apply(self, frame: np.ndarray) -> np.ndarray:
        """Feeds one ``[H, W, 3]`` uint8 frame to the model and returns its ``[H, W]`` uint8 {0, 1} mask."""
        moving = self._mog2.apply(frame).astype(bool)  # eq. 1-2, per pixel
        bins = self._chroma_bins(frame)
        n = self._seen.size
        here = np.bincount(bins.ravel(), minlength=n).astype(np.float32)  # this frame's colour histogram
        self._seen += here
        self._moving += np.bincount(bins[moving], minlength=n)
        side = (self._BINS, self._BINS)
        # Neighbouring bins pool their counts (3x3 box), so rare in-between colours inherit their neighbours' rate.
        seen = cv2.blur(self._seen.reshape(side), (3, 3)).ravel()
        rate = cv2.blur(self._moving.reshape(side), (3, 3)).ravel() / np.maximum(seen, 1e-6)
        # The background's motion rate: mean over the frame's least-moving bg_share of pixels.
        order = np.argsort(rate)
        cum = np.cumsum(here[order])
        low = order[: int(np.searchsorted(cum, self.bg_share * cum[-1])) + 1]
        bg_rate = float((rate[low] * here[low]).sum() / max(here[low].sum(), 1.0))
        fg_bins = (rate > self.ratio * bg_rate + self.margin).astype(np.uint8)
        return cv2.medianBlur(fg_bins[bins], 3)
