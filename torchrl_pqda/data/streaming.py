"""A background source that streams a whole image folder (Places365-size): fresh images for every batch.

:class:`~torchrl_pqda.data.backgrounds.ImageFolderBackground` decodes up to ``pool_size`` files once and samples
crops of those for the whole run, which is right for a small folder and the embedded default but uses a few
hundred of Places365's 1.8M images. DMC-GB's loader instead draws fresh images every batch (a torchvision
``ImageFolder`` through a ``DataLoader``: a random file, a random-resized crop, a horizontal flip). So does
:class:`StreamingImageBackground`: every :meth:`~StreamingImageBackground.draw` takes the next batch of a
``DataLoader`` whose worker processes decode ahead, so the update waits only when the workers fall behind
(:attr:`~StreamingImageBackground.wait_seconds` says how long it did).

Seeded: image ``i`` of the stream is a function of ``(seed, i)`` (which file, which crop, whether flipped), and
the loader keeps the stream's order whatever its worker count, so the same seed gives the same backgrounds. Memory
is bounded by the batches in flight (``workers * prefetch`` batches of ``batch`` images at the frame size).
"""

from __future__ import annotations

import itertools
import math
import multiprocessing as mp
import os
import time
from collections.abc import Sequence

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from torchrl_pqda.data.background_source import BackgroundDraw, BackgroundSource, Motion
from torchrl_pqda.media import FrameSource, as_size, load_image

__all__ = ["StreamingImageBackground", "StreamingVideoBackground", "random_resized_crop"]


def random_resized_crop(img: np.ndarray, size: tuple[int, int], rng: np.random.Generator,
                        scale: tuple[float, float] = (0.08, 1.0), ratio: tuple[float, float] = (3 / 4, 4 / 3),
                        flip: bool = True) -> np.ndarray:
    """torchvision's ``RandomResizedCrop`` (area fraction in ``scale``, log-uniform aspect ratio in ``ratio``, ten
    tries, then the central crop of the nearest ratio) and ``RandomHorizontalFlip``, on a uint8 ``[H, W, 3]``.

    Examples:
        >>> random_resized_crop(np.zeros((60, 80, 3), np.uint8), (16, 16), np.random.default_rng(0)).shape
        (16, 16, 3)
    """
    import cv2

    h, w = img.shape[:2]
    area = h * w
    for _ in range(10):
        target = area * rng.uniform(*scale)
        aspect = math.exp(rng.uniform(math.log(ratio[0]), math.log(ratio[1])))
        cw, ch = round(math.sqrt(target * aspect)), round(math.sqrt(target / aspect))
        if 0 < cw <= w and 0 < ch <= h:
            y, x = int(rng.integers(0, h - ch + 1)), int(rng.integers(0, w - cw + 1))
            break
    else:  # the central crop, its ratio clamped into the range
        aspect = min(max(w / h, ratio[0]), ratio[1])
        cw, ch = (w, round(w / aspect)) if w / h < ratio[0] else (round(h * aspect), h)
        cw, ch = min(cw, w), min(ch, h)
        y, x = (h - ch) // 2, (w - cw) // 2
    crop = img[y:y + ch, x:x + cw]
    out = cv2.resize(crop, (size[1], size[0]), interpolation=cv2.INTER_AREA if ch >= size[0] else cv2.INTER_LINEAR)
    if flip and rng.random() < 0.5:
        out = out[:, ::-1]
    return np.ascontiguousarray(out)


class _Stream(Dataset):
    """Image ``i`` of a seeded stream: a random file of ``files``, randomly cropped and flipped, as CHW uint8."""

    def __init__(self, files: Sequence[str], size: tuple[int, int], seed: int, scale: tuple[float, float]) -> None:
        self.files, self.size, self.seed, self.scale = list(files), size, seed, scale

    def __len__(self) -> int:  # the stream is endless; the sampler decides what is read
        return 2**62

    def __getitem__(self, i: int) -> torch.Tensor:
        rng = np.random.default_rng([self.seed, i])
        for _ in range(8):  # an undecodable file: the next draw of the same item's generator
            path = self.files[int(rng.integers(len(self.files)))]
            try:
                img = load_image(path)
                break
            except ValueError:
                continue
        else:
            raise ValueError(f"eight random files of the stream failed to decode (the last: {path!r})")
        return torch.from_numpy(random_resized_crop(img, self.size, rng, self.scale)).permute(2, 0, 1)


class _ClipStream(Dataset):
    """Clip ``i`` of a seeded stream of whole clips (a new random order of every clip per pass), decoded at the
    frame size as uint8 ``[T, 3, H, W]``; an undecodable clip is an empty tensor (the consumer takes the next)."""

    def __init__(self, frames: FrameSource, size: tuple[int, int], seed: int, max_frames: int | None) -> None:
        self.frames, self.size, self.seed, self.max_frames = frames, size, seed, max_frames

    def __len__(self) -> int:
        return 2**62

    def __getitem__(self, i: int) -> torch.Tensor:
        epoch, k = divmod(i, len(self.frames))
        item = int(np.random.default_rng([self.seed, epoch]).permutation(len(self.frames))[k])
        try:
            clip = self.frames.decode(item, size=self.size, max_frames=self.max_frames)
        except Exception:  # noqa: BLE001 - any decoder failure: an unreadable clip, skipped
            return torch.empty(0, 3, *self.size, dtype=torch.uint8)
        return torch.from_numpy(clip).permute(0, 3, 1, 2).contiguous()


class _Count(Sampler):
    """0, 1, 2, ... from ``start``: the stream's item numbers, in order."""

    def __init__(self, start: int = 0) -> None:
        self.start = start

    def __iter__(self):
        return itertools.count(self.start)

    def __len__(self) -> int:
        return 2**62


class StreamingImageBackground(BackgroundSource):
    """Fresh images from a whole folder tree for every batch, decoded ahead by ``DataLoader`` workers.

    Each :meth:`draw` takes the next ``batch`` images of the stream as the pool it draws from: with ``"static"``
    (one image per sample) or ``"pan"`` each sample gets its own fresh image, with ``"per_frame"`` each stacked
    frame (the stream's batches are joined when one is too small). ``"video"`` needs clips: refused.

    Args:
        root: a folder of images (searched recursively: Places365's ``train/<category>/*.jpg``), or a still-image
            :class:`~torchrl_pqda.media.FrameSource`.
        size: ``(H, W)`` of the images (the observation size).
        batch: images decoded per loader batch (at least the samples of one draw: the buffer's batch size).
        workers: ``DataLoader`` worker processes (0: decoded in the calling thread, for tests and debugging).
        prefetch: batches each worker decodes ahead.
        scale: the crop's area fraction (torchvision's ``RandomResizedCrop`` default: ``(0.08, 1.0)``).
        seed: the stream's seed.

    Attributes:
        frames: every file of the folder (what the disjointness check against evaluation reads).
        wait_seconds: total time :meth:`draw` waited for the workers.
        draws: number of draws.
    """

    def __init__(
        self,
        root: str | os.PathLike | FrameSource,
        size: int | Sequence[int] = 84,
        batch: int = 256,
        workers: int = 2,
        prefetch: int = 2,
        scale: tuple[float, float] = (0.08, 1.0),
        seed: int = 0,
    ) -> None:
        frames = root if isinstance(root, FrameSource) else FrameSource.images(root)
        if not frames.is_still:
            raise ValueError(f"StreamingImageBackground needs still images, got a source of {frames.kind}")
        for name, value, low in (("batch", batch, 1), ("workers", workers, 0), ("prefetch", prefetch, 1)):
            if not isinstance(value, int) or value < low:
                raise ValueError(f"{name} must be an int >= {low}, got {value!r}")
        self.frames, self.root, self.num_files = frames, frames.root, len(frames)
        self.batch, self.workers, self.prefetch, self.seed = batch, workers, prefetch, seed
        self._stream = _Stream([str(p) for p in frames.items], as_size(size), seed, scale)
        self._batches = None
        self.wait_seconds, self.draws = 0.0, 0
        super().__init__(self._next())  # the first batch: a pool to report the size of

    def _loader(self):
        # fork where the OS has it: torchrl sets "spawn" for its env workers, and a spawned decoder re-imports the
        # package (seconds each). The workers only decode files (no CUDA, no threads of their own), and the loader
        # starts at the first draw, which the recipe makes in its preflight, before any other thread runs.
        context = "fork" if self.workers and "fork" in mp.get_all_start_methods() else None
        loader = DataLoader(self._stream, batch_size=self.batch, sampler=_Count(), num_workers=self.workers,
                            prefetch_factor=self.prefetch if self.workers else None,
                            persistent_workers=self.workers > 0, multiprocessing_context=context)
        return iter(loader)

    def _next(self) -> torch.Tensor:
        if self._batches is None:
            self._batches = self._loader()
        return next(self._batches)

    def draw(self, n: int, num_frames: int, generator: torch.Generator | None = None,
             motion: Motion | None = None) -> BackgroundDraw:
        """The next fresh images of the stream for ``n`` samples of ``num_frames`` frames (see the class)."""
        motion = motion or "static"
        if motion == "video":
            raise ValueError(f"motion='video' needs a video source, got {self!r}; use 'per_frame' or 'pan'")
        need = n * num_frames if motion == "per_frame" else n
        t0 = time.perf_counter()
        chunks = [self._next()]
        while sum(len(c) for c in chunks) < need:
            chunks.append(self._next())
        self.wait_seconds += time.perf_counter() - t0
        self.draws += 1
        pool = chunks[0] if len(chunks) == 1 else torch.cat(chunks)
        self.pool = pool
        idx = torch.arange(need).view(n, -1).expand(n, num_frames)  # each sample (or frame) its own image
        window = super().draw(n, num_frames, generator, "pan").window if motion == "pan" else None
        return BackgroundDraw(idx, window, pool)

    def close(self) -> None:
        """Stop the worker processes (they also stop when the source is garbage-collected)."""
        self._batches = None

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_batches"] = None  # a copy starts its own workers, from the stream's start
        return state

    def __repr__(self) -> str:
        return (f"{type(self).__name__}({self.num_files} files under {str(self.root)!r}, fresh images every batch "
                f"at {self.size[0]}x{self.size[1]}, {self.workers} workers)")


class StreamingVideoBackground(BackgroundSource):
    """The clips of a large video folder through a bounded cache of decoded clips that workers keep refreshing.

    :class:`~torchrl_pqda.data.backgrounds.VideoFolderBackground` decodes every clip once, at start (DMC-GB's 50
    video_hard clips here: 25k frames, 505 MB at 84x84, minutes of decoding). This source holds ``cache_clips``
    decoded clips; every ``refresh_every`` draws the oldest is replaced by the next clip of a seeded stream (every
    clip once per pass, in a new random order each pass), decoded ahead by ``DataLoader`` worker processes, so
    that over a run every clip of the folder is seen while memory stays at ``cache_clips`` clips. Draws are those
    of a pool of the cached clips (``motion="video"``: consecutive frames of one clip; other motions: its frames
    as stills). Same seed, same clips in the same order, whatever the worker count.

    Args:
        root: a folder of videos (DMC-GB's ``video{i}.mp4``) or of DAVIS-style frame folders, or a clip
            :class:`~torchrl_pqda.media.FrameSource`.
        size: ``(H, W)`` of the frames (the observation size).
        cache_clips: decoded clips held at once (memory: ``cache_clips * max_frames * 3 * H * W`` bytes at most).
        refresh_every: draws between two replacements of a cached clip.
        workers: ``DataLoader`` worker processes (0: decoded in the calling thread).
        max_frames: at most this many frames decoded per clip.
        seed: the stream's seed.

    Attributes:
        frames: every clip of the folder (what the disjointness check against evaluation reads).
        wait_seconds: total time :meth:`draw` waited for the workers.
        draws: number of draws; ``clips_seen``: clips decoded so far.
    """

    def __init__(self, root: str | os.PathLike | FrameSource, size: int | Sequence[int] = 84, cache_clips: int = 16,
                 refresh_every: int = 16, workers: int = 2, max_frames: int | None = 500, seed: int = 0) -> None:
        frames = root if isinstance(root, FrameSource) else FrameSource.clips(root)
        if frames.is_still:
            raise ValueError("StreamingVideoBackground needs clips (videos or frame folders), got still images")
        for name, value, low in (("cache_clips", cache_clips, 1), ("refresh_every", refresh_every, 1),
                                 ("workers", workers, 0)):
            if not isinstance(value, int) or value < low:
                raise ValueError(f"{name} must be an int >= {low}, got {value!r}")
        self.frames, self.root, self.num_files = frames, frames.root, len(frames)
        self.refresh_every, self.workers, self.seed = refresh_every, workers, seed
        self._stream = _ClipStream(frames, as_size(size), seed, max_frames)
        self._clips_iter = None
        self.wait_seconds, self.draws, self.clips_seen = 0.0, 0, 0
        self._device = None
        self._cache = [self._next_clip() for _ in range(min(cache_clips, len(frames)))]
        self._oldest = 0
        self._set_pool()

    def _next_clip(self) -> torch.Tensor:
        if self._clips_iter is None:
            context = "fork" if self.workers and "fork" in mp.get_all_start_methods() else None  # as the images'
            self._clips_iter = iter(DataLoader(self._stream, batch_size=None, sampler=_Count(self.clips_seen),
                                               num_workers=self.workers, prefetch_factor=2 if self.workers else None,
                                               persistent_workers=self.workers > 0, multiprocessing_context=context))
        for _ in range(len(self.frames)):  # an unreadable clip: the next one of the stream
            clip = next(self._clips_iter)
            self.clips_seen += 1
            if len(clip):
                return clip
        raise ValueError(f"no clip of the {len(self.frames)} under {str(self.root)!r} decodes")

    def _set_pool(self) -> None:
        pool = torch.cat(self._cache)
        BackgroundSource.__init__(self, pool if self._device is None else pool.to(self._device),
                                  clip_lengths=[len(c) for c in self._cache])

    def to(self, device: torch.device | str) -> StreamingVideoBackground:
        self._device = device
        return super().to(device)

    def draw(self, n: int, num_frames: int, generator: torch.Generator | None = None,
             motion: Motion | None = None) -> BackgroundDraw:
        """A draw from the cached clips (see :meth:`BackgroundSource.draw`); every ``refresh_every`` draws the
        oldest cached clip is first replaced by the stream's next."""
        if self.draws and self.draws % self.refresh_every == 0:
            t0 = time.perf_counter()
            self._cache[self._oldest] = self._next_clip()
            self.wait_seconds += time.perf_counter() - t0
            self._oldest = (self._oldest + 1) % len(self._cache)
            self._set_pool()
        self.draws += 1
        return super().draw(n, num_frames, generator, motion)._replace(pool=self.pool)

    def close(self) -> None:
        """Stop the worker processes (they also stop when the source is garbage-collected)."""
        self._clips_iter = None

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_clips_iter"] = None  # a copy continues the stream with workers of its own
        return state

    def __repr__(self) -> str:
        return (f"{type(self).__name__}({self.num_files} clips under {str(self.root)!r}, {len(self._cache)} "
                f"decoded at {self.size[0]}x{self.size[1]}, one replaced every {self.refresh_every} draws, "
                f"{self.workers} workers)")

