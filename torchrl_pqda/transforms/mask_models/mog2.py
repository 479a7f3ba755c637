"""Zivkovic's MOG2 per-pixel background mixture: the paper's mask generator (PQDA eq. 1-2)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

ShadowHandling = Literal["background", "foreground"]

__all__ = ["MOG2Model", "MOG2Params", "ShadowHandling"]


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

    Examples:
        >>> MOG2Params(history=200).var_threshold
        16.0
        >>> MOG2Params(history=0)
        Traceback (most recent call last):
        ...
        ValueError: history (T) must be >= 1, got 0.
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
    """One environment's MOG2 background model (eq. 1-2), the paper's mask generator.

    Each pixel's background is an ``M``-component Gaussian mixture over its last ``T`` values (eq. 2); a pixel
    is foreground when that mixture finds it unlikely (eq. 1). It holds an OpenCV object, which does not pickle:
    :class:`~torchrl_pqda.transforms.gmm_mask.GMMMaskTransform` builds a new model instead of copying one.

    Examples:
        >>> import numpy as np
        >>> model = MOG2Model(MOG2Params())
        >>> frame = np.zeros((32, 32, 3), np.uint8)
        >>> for _ in range(20):  # a still, black background
        ...     _ = model.apply(frame)
        >>> frame[8:16, 8:16] = 255  # an object appears
        >>> int(model.apply(frame).sum())
        64
    """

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
