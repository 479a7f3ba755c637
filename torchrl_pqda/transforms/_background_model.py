"""Per-environment background models behind :class:`~torchrl_pqda.transforms.gmm_mask.GMMMaskTransform`.

Each model sees the frames of one environment, in order, as ``[H, W, C]`` uint8 numpy arrays, and returns a
``[H, W]`` uint8 foreground mask with values ``{0, 1}``. They hold OpenCV objects, which do not pickle: the
transform rebuilds them instead of copying them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

ShadowHandling = Literal["background", "foreground"]

__all__ = ["ColourMotionModel", "MOG2Model", "MOG2Params", "ShadowHandling"]


@dataclass(frozen=True)
class MOG2Params:
    """Zivkovic's MOG2 settings (OpenCV ``createBackgroundSubtractorMOG2``), in the paper's names.

    Attributes:
        history: ``T``, the number of recent frames the mixture of eq. 2 is estimated from.
        var_threshold: ``c_thr`` of eq. 1, as OpenCV's squared Mahalanobis distance of a pixel to a
            background component (a larger value marks fewer pixels as foreground).
        n_mixtures: ``M``, the number of Gaussian components per pixel in eq. 2.
        learning_rate: the update rate of the mixture; ``-1`` lets OpenCV use ``1 / min(frames seen, T)``.
        detect_shadows: let MOG2 label shadows (darker copies of the background) separately.
        shadows: what a detected shadow becomes in the mask.
    """

    history: int = 500
    var_threshold: float = 16.0
    n_mixtures: int = 5
    learning_rate: float = -1.0
    detect_shadows: bool = True
    shadows: ShadowHandling = "background"

    def __post_init__(self) -> None:
        if self.history < 1:
            raise ValueError(f"history (T) must be >= 1, got {self.history}.")
        if self.var_threshold <= 0:
            raise ValueError(f"var_threshold (c_thr) must be > 0, got {self.var_threshold}.")
        if self.n_mixtures < 1:
            raise ValueError(f"n_mixtures (M) must be >= 1, got {self.n_mixtures}.")
        if not (self.learning_rate == -1 or 0.0 <= self.learning_rate <= 1.0):
            raise ValueError(f"learning_rate must be -1 (automatic) or in [0, 1], got {self.learning_rate}.")
        if self.shadows not in ("background", "foreground"):
            raise ValueError(f"shadows must be 'background' or 'foreground', got {self.shadows!r}.")


class MOG2Model:
    """One environment's MOG2 background model (eq. 1-2), the paper's mask generator."""

    def __init__(self, params: MOG2Params):
        self.params = params
        self._mog = cv2.createBackgroundSubtractorMOG2(
            history=params.history, varThreshold=params.var_threshold, detectShadows=params.detect_shadows
        )
        self._mog.setNMixtures(params.n_mixtures)
        # OpenCV marks shadows 127 and foreground 255.
        self._fg_min = 100 if params.shadows == "foreground" else 200

    def apply(self, frame: np.ndarray) -> np.ndarray:
        """Feeds one ``[H, W, C]`` uint8 frame to the model and returns its ``[H, W]`` uint8 {0, 1} mask."""
        raw = self._mog.apply(frame, learningRate=self.params.learning_rate)  # eq. 2 update, eq. 1 test
        return (raw >= self._fg_min).astype(np.uint8)


class ColourMotionModel:
    """MOG2's temporal cue pooled over colour: the mask mode that reaches ground-truth-level masks.

    The training look of an environment is fixed, so the agent and the background differ by colour, but not
    pixel by pixel: a tracking camera slides the floor, which per-pixel MOG2 (eq. 1-2) reads as foreground,
    and a still agent fades into MOG2's background. Pooled over colours, the errors cancel: for each bin of a
    global chromaticity histogram (``r / (r+g+b)``, ``b / (r+g+b)``, so shading and the skybox gradient share a
    bin) the model counts, over every frame it has seen, how often a pixel of that colour was MOG2 foreground.
    Agent colours move often; floor and sky colours rarely (their motion is the floor's edges only). A pixel is
    foreground when its colour's motion rate exceeds ``ratio`` times the background's rate (the mean rate over
    the 70% of the frame's pixels with the lowest rates) plus ``margin``; a 3x3 median filter removes specks.

    Nothing is trained and no label is used: the statistics are learnt online from the frames, per env.
    This is our extension (the paper uses per-pixel MOG2 only).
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
