"""Strong change from a per-pixel background, pooled over colour: ``GMMMaskTransform(method="colour_change")``."""

from __future__ import annotations

from typing import ClassVar

import cv2
import numpy as np

__all__ = ["ColourChangeModel", "fill_holes", "otsu_split"]


def otsu_split(levels: np.ndarray, floor: float = 0.0) -> np.ndarray:
    """Otsu's split of a uint8 image: 1 where a pixel is above the cut maximising between-class variance.

    ``floor``: the cut is at least this level, so an image with nothing above it is all 0 (Otsu alone always
    splits, even an image of one class).

    Examples:
        >>> import numpy as np
        >>> levels = np.array([[1, 1, 2, 40], [1, 2, 45, 1]], np.uint8)
        >>> otsu_split(levels).tolist()
        [[0, 0, 0, 1], [0, 0, 1, 0]]
        >>> int(otsu_split(np.array([[0, 1, 2, 3]], np.uint8)).sum()), int(otsu_split(levels * 0 + 2, 3).sum())
        (2, 0)
    """
    cut = max(cv2.threshold(levels, 0, 1, cv2.THRESH_BINARY | cv2.THRESH_OTSU)[0], floor)
    return (levels > cut).view(np.uint8)


def fill_holes(mask: np.ndarray, max_area: int) -> np.ndarray:
    """Marks foreground the background regions of ``mask`` enclosed by foreground, up to ``max_area`` pixels each.

    A region is enclosed when it does not touch the frame's border (4-connected regions). One flood fill from
    the border finds every enclosed pixel; the regions are labelled only when they are more than ``max_area``
    pixels together (some region may then be too large to fill).

    Examples:
        >>> import numpy as np
        >>> ring = np.zeros((9, 9), np.uint8)
        >>> ring[2:7, 2:7] = 1
        >>> ring[4, 4] = 0  # a one-pixel hole
        >>> int(fill_holes(ring, max_area=4).sum()), int(fill_holes(ring, max_area=0).sum())
        (25, 24)
    """
    if max_area <= 0:
        return mask
    # The background, with a background ring around the frame: flooding from the ring reaches every
    # background pixel connected to the border; what is left is enclosed.
    enclosed = cv2.copyMakeBorder(1 - mask, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=1)
    cv2.floodFill(enclosed, None, (0, 0), 0, flags=4)
    enclosed = enclosed[1:-1, 1:-1]
    area = cv2.countNonZero(enclosed)
    if area == 0:
        return mask
    if area > max_area:  # label the enclosed regions, keep the small ones
        _, labels, stats, _ = cv2.connectedComponentsWithStats(enclosed, connectivity=4)
        small = stats[:, cv2.CC_STAT_AREA] <= max_area
        small[0] = False  # label 0: not enclosed
        enclosed = small.astype(np.uint8)[labels]
    return mask | enclosed


class ColourChangeModel:
    """Colours that often differ strongly from their pixel's background are foreground.

    Three parts, all learnt online from one environment's frames (no training, no label, no simulator state):

    1. **A per-pixel background** ``B``: the running mean of the first ``mean_frames`` frames, then an
       approximate running median (``B += clip(frame - B, -step, step)`` per channel), which a passing object barely
       moves while a slow change (a light, a tracking camera's sky) is followed. It stands in for MOG2's mixture
       (eq. 2) with one mode, at a fraction of the cost.
    2. **Motion-magnitude conditioning**: a pixel *changed* when some channel differs from ``B`` by more than
       ``change_threshold`` (of 255). The agent differs from the floor and sky by far more than the floor's own
       checker, a reflection or a sliding grid line does, so those do not count as change.
    3. **Colour statistics learnt across episodes**: for each colour bin (chromaticity ``r/(r+g+b)``,
       ``b/(r+g+b)`` in 32x32 bins, times ``levels`` brightness levels of ``max(r, g, b)``, so a grey robot
       and a white table differ) the model counts the pixels seen and the pixels changed, over every frame it
       was fed, episodes included. The counts are pooled with the neighbouring chromaticity bins (3x3) and a
       frame in which fewer than ``min_changed`` of the pixels changed is not counted (a still scene says
       nothing about colours). A colour's *change rate* is changed / seen. A frame's pixels are split by Otsu's
       threshold on their colours' rates, raised to ``rate_power`` (in 64 levels), and the high side is the mask.
       The power (< 1) compresses high rates, so a small part that moves far faster than the rest of the body (a
       finger's tip) does not pull the split above the body. A colour changed in fewer than ``min_rate`` of its
       appearances is never foreground: with no moving object in view (a cart driven out of the frame), Otsu would
       otherwise split the background itself in two. Enclosed background holes up to ``max_hole`` of the frame are
       then filled (a hinge cap that never moves, inside a moving part).
    4. **A cold start by border contrast**: until a first frame with change is counted, no colour has a rate and
       the split would mark nothing. Then the mask is the pixels whose colour (pooled over 3x3 chromaticity bins)
       appears nowhere on the frame's ``cold_border``-pixel border: DMC's cameras frame the agent inside its
       background. This covers an agent that has not moved yet (a cart that random actions at one physics step
       per frame barely push for the first ~50 frames). From the first frame with motion the rates' mask takes
       over, joined by the border-contrast mask for the first ``mean_frames`` frames: while the background is
       the mean of frames with the agent in them, only the parts that moved since the first frames count as
       change (a cheetah's legs, not its still torso), so the rates alone mark a fraction of the agent. A border
       contrast that marks more than ``cold_area`` of the frame is not an agent framed by its background but a
       textured background whose own colours are off the border: it then marks nothing.

    Why across episodes: an object re-placed at each reset but still within an episode (a reach target, a box)
    differs from the background learnt in earlier episodes, so its colour gains change counts episode after
    episode, while the colours of the table and floor keep near-zero rates. This is our design: the paper uses
    per-pixel MOG2 (eq. 1-2, ``method="mog2"``). Mask quality and cost per setting are in ``results/masks/``.

    Args:
        change_threshold: per-channel difference from the background (0-255) above which a pixel changed.
        levels: brightness levels per chromaticity bin.
        step: approximate-median step of the background per frame (0-255 per channel).
        mean_frames: frames the background is the running mean of before the median updates start.
        min_changed: share of a frame's pixels that must have changed for the frame to update the counts.
        max_hole: largest enclosed hole filled, as a share of the frame's pixels.
        min_rate: change rate below which a colour is never foreground.
        rate_power: power of the change rates Otsu's split sees (1: the rates themselves).
        cold_border: width in pixels of the border whose colours are background in the cold start (0: no cold
            start, the mask is empty until a change is counted).
        cold_area: largest share of the frame the border contrast may mark (DMC's agents fill 2-10%).

    Examples:
        >>> import numpy as np
        >>> model = ColourChangeModel()
        >>> frame = np.zeros((32, 32, 3), np.uint8)
        >>> frame[..., 2] = 120  # a blue background
        >>> for t in range(30):  # an orange square sliding right
        ...     f = frame.copy()
        ...     f[10:18, t % 24 : t % 24 + 8] = (230, 150, 60)
        ...     mask = model.apply(f)
        >>> int(mask.sum()), int(mask[10:18, 5:13].sum())  # 29 % 24 = 5: the square, and only it
        (64, 64)
    """

    _CHROMA = 32  # chromaticity bins per axis
    _SCALE = 1.5  # chromaticity in [0, 2/3) fills the bins; more saturated colours share the last bin
    _RATE_LEVELS = 64  # change rates are split in this many levels for Otsu's threshold
    _LUTS: ClassVar[dict[int, np.ndarray]] = {}  # levels -> colour bin of every 6-bit-per-channel colour, built once

    def __init__(
        self,
        change_threshold: float = 50.0,
        levels: int = 2,
        step: float = 2.0,
        mean_frames: int = 20,
        min_changed: float = 0.003,
        max_hole: float = 0.006,
        min_rate: float = 0.05,
        rate_power: float = 0.8,
        cold_border: int = 2,
        cold_area: float = 0.15,
    ):
        if not 0 < change_threshold < 255:
            raise ValueError(f"change_threshold must be in (0, 255), got {change_threshold}.")
        if levels < 1:
            raise ValueError(f"levels must be >= 1, got {levels}.")
        if step <= 0:
            raise ValueError(f"step must be > 0, got {step}.")
        if mean_frames < 0:
            raise ValueError(f"mean_frames must be >= 0, got {mean_frames}.")
        if not 0 <= min_changed < 1 or not 0 <= max_hole < 1:
            raise ValueError(f"min_changed and max_hole are shares in [0, 1), got {min_changed} and {max_hole}.")
        if not 0 <= min_rate < 1:
            raise ValueError(f"min_rate must be in [0, 1), got {min_rate}.")
        if not 0 < rate_power <= 1:
            raise ValueError(f"rate_power must be in (0, 1], got {rate_power}.")
        if cold_border < 0:
            raise ValueError(f"cold_border must be >= 0 pixels, got {cold_border}.")
        if not 0 < cold_area <= 1:
            raise ValueError(f"cold_area must be a share in (0, 1], got {cold_area}.")
        self.change_threshold, self.levels, self.step, self.mean_frames = change_threshold, levels, step, mean_frames
        self.min_changed, self.max_hole = min_changed, max_hole
        self.min_rate, self.rate_power, self.cold_border, self.cold_area = min_rate, rate_power, cold_border, cold_area
        self._min_level = min_rate**rate_power * self._RATE_LEVELS  # min_rate on the scale Otsu splits
        self._lut = self._colour_lut(levels)
        # per colour bin: pixels seen (in counted frames), and of those, pixels changed from their background
        self._counts = np.zeros((self._CHROMA * self._CHROMA * levels, 2), np.float32)
        self._background: np.ndarray | None = None  # [H, W, 3] float32
        self._frames = 0

    @classmethod
    def _colour_lut(cls, levels: int) -> np.ndarray:
        if levels not in cls._LUTS:
            q = np.arange(64, dtype=np.float32) * 4 + 2  # centre of each 6-bit channel value
            # index order of _bins: red in bits 0-5, green 6-11, blue 12-17
            blue, green, red = np.meshgrid(q, q, q, indexing="ij")
            rgb = np.stack([red, green, blue], -1) + 1.0
            scale = cls._CHROMA * cls._SCALE / rgb.sum(-1)
            r = np.minimum((rgb[..., 0] * scale).astype(np.int32), cls._CHROMA - 1)
            b = np.minimum((rgb[..., 2] * scale).astype(np.int32), cls._CHROMA - 1)
            level = np.minimum((rgb.max(-1) / 256.0 * levels).astype(np.int32), levels - 1)
            # bin index (r, b, level), level fastest: the counts reshape to a [32, 32, levels] image; intp, as
            # numpy indexes and counts with it (an int16 table costs a conversion per use)
            cls._LUTS[levels] = ((r * cls._CHROMA + b) * levels + level).astype(np.intp).ravel()
        return cls._LUTS[levels]

    def _bins(self, frame: np.ndarray) -> np.ndarray:
        # One uint32 per pixel (R | G << 8 | B << 16: the bytes read little-endian), then 6 bits of each channel:
        # cheaper than three shifts of three channel views.
        v = cv2.cvtColor(frame, cv2.COLOR_RGB2RGBA).view("<u4")[..., 0]
        return self._lut[((v >> 2) & 0x3F) | ((v >> 4) & 0xFC0) | ((v >> 6) & 0x3F000)]

    def _changed(self, frame: np.ndarray) -> np.ndarray:
        """Pixels that differ from the background by more than the threshold; then updates the background."""
        f = frame.astype(np.float32)
        bg = self._background
        if bg is None:
            bg = self._background = f.copy()
        diff = cv2.absdiff(f, bg)
        changed = np.maximum(np.maximum(diff[..., 0], diff[..., 1]), diff[..., 2]) > self.change_threshold
        self._frames += 1
        if self._frames <= self.mean_frames:  # running mean
            bg += (f - bg) / self._frames
        else:  # approximate median: bg + clip(f - bg, -step, step)
            np.minimum(np.maximum(f, bg - self.step, out=f), bg + self.step, out=bg)
        return changed

    def _pooled(self, per_bin: np.ndarray) -> np.ndarray:
        """``per_bin`` (one row per colour bin, in ``_counts``' order) averaged over each bin's 3x3 chromaticity
        neighbours of the same brightness level, in the same shape (ratios and zeros are those of the sums)."""
        side = (self._CHROMA, self._CHROMA, -1)  # the bin index is (r, b, level): level and columns are channels
        return cv2.blur(per_bin.reshape(side), (3, 3), borderType=cv2.BORDER_CONSTANT).reshape(per_bin.shape)

    def _rates(self) -> np.ndarray:
        """Each colour bin's change rate (counts pooled over 3x3 chromaticity bins) to ``rate_power``, in 64 levels."""
        counts = self._pooled(self._counts)
        rate = (counts[:, 1] / np.maximum(counts[:, 0], 1e-6)) ** self.rate_power
        return np.minimum(rate * self._RATE_LEVELS, self._RATE_LEVELS - 1).astype(np.uint8)

    def _off_border(self, bins: np.ndarray) -> np.ndarray:
        """1 where a pixel's colour (pooled over 3x3 chromaticity bins) is not on the frame's border, unless that is
        more than ``cold_area`` of the frame (then 0 everywhere): the cold start."""
        b = self.cold_border
        if b == 0 or 2 * b >= min(bins.shape):
            return np.zeros(bins.shape, np.uint8)
        border = np.concatenate([bins[:b].ravel(), bins[-b:].ravel(), bins[b:-b, :b].ravel(), bins[b:-b, -b:].ravel()])
        seen = self._pooled(np.bincount(border, minlength=self._counts.shape[0]).astype(np.float32))
        mask = (seen == 0)[bins].view(np.uint8)
        return mask if cv2.countNonZero(mask) <= self.cold_area * mask.size else np.zeros_like(mask)

    def apply(self, frame: np.ndarray) -> np.ndarray:
        """Feeds one ``[H, W, 3]`` uint8 frame to the model and returns its ``[H, W]`` uint8 {0, 1} mask."""
        if frame.ndim != 3 or frame.shape[-1] != 3:
            raise ValueError(f"ColourChangeModel needs [H, W, 3] RGB frames, got shape {frame.shape}.")
        changed = self._changed(frame)
        bins = self._bins(frame)
        if np.count_nonzero(changed) >= self.min_changed * changed.size:
            n = self._counts.shape[0]
            self._counts[:, 0] += np.bincount(bins.ravel(), minlength=n)
            self._counts[:, 1] += np.bincount(bins[changed], minlength=n)
        if not self._counts[:, 0].any():  # cold: no frame counted yet (a counted frame adds all its pixels)
            mask = self._off_border(bins)
        else:  # Otsu over the frame's pixels, by their colour's rate
            mask = otsu_split(self._rates()[bins], self._min_level)
            if self._frames <= self.mean_frames:  # the background is still a mean of these very frames: see 4.
                mask |= self._off_border(bins)
        return fill_holes(mask, int(self.max_hole * mask.size))
