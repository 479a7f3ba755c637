"""Background sources for sampling-time augmentation (FBDA's ``b_t ~ D`` in eq. 3, overlay images).

Each decodes the files of a :class:`~torchrl_pqda.media.FrameSource` **once**, at construction, into the uint8
pool of a :class:`~torchrl_pqda.data.background_source.BackgroundSource` (whose ``sample`` contract they share):
:class:`ImageFolderBackground` (any tree of jpg/png, Places365's ``train`` layout included),
:class:`VideoFolderBackground` (DMC-GB's ``video{i}.mp4`` layout, or DAVIS-style frame folders),
:class:`SkimageBackground` (the real photographs that scikit-image ships, the default: no download).
:func:`make_background` picks one from a config value; :class:`LazyBackground` builds it at the first batch's
frame size. Listing and decoding live in :mod:`torchrl_pqda.media`.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np
import torch

from torchrl_pqda.data.background_source import BackgroundSource
from torchrl_pqda.media import (
    SKIMAGE_TRAIN_PHOTOS,
    VIDEO_EXTENSIONS,
    FrameSource,
    as_size,
    list_videos,
    random_crop_resize,
)

__all__ = [
    "STREAM_CLIPS",
    "BackgroundSpec",
    "ImageFolderBackground",
    "LazyBackground",
    "SkimageBackground",
    "VideoFolderBackground",
    "background_frames",
    "default_background",
    "make_background",
]


class ImageFolderBackground(BackgroundSource):
    """Natural images from a folder tree (any jpg/png/...; Places365's ``train`` layout included).

    At construction, up to ``max_files`` files (a seeded random subset when there are more) are decoded once
    with OpenCV and cut into ``pool_size`` random crops resized to ``size`` (several crops per image when there
    are fewer images than ``pool_size``). Sampling draws from that uint8 pool: no decode.

    Args:
        root: folder to search recursively, or a still-image :class:`~torchrl_pqda.media.FrameSource`.
        pool_size: number of crops in the pool (memory: ``pool_size * 3 * H * W`` bytes; 4096 at 84x84 is 87 MB).
        size: ``(H, W)`` of the pool (use the observation size).
        max_files: at most this many files are decoded (defaults to ``pool_size``).
        crop_scale: side of each crop as a fraction of the largest crop that fits (see
            :func:`~torchrl_pqda.media.random_crop_resize`).
        seed: seed of the file subset and the crops.

    Attributes:
        frames: the :class:`~torchrl_pqda.media.FrameSource` of the files that were decoded.

    Raises:
        FileNotFoundError: ``root`` does not exist.
        ValueError: no image under ``root``, or none decodes. A few undecodable files are skipped with one warning.

    Examples:
        >>> import tempfile, os, cv2, numpy as np
        >>> d = tempfile.mkdtemp()
        >>> for i in range(3):
        ...     _ = cv2.imwrite(os.path.join(d, f"{i}.png"), np.full((40, 60, 3), 80 * i, np.uint8))
        >>> src = ImageFolderBackground(d, pool_size=6, size=16, seed=0)
        >>> src.sample(4, num_frames=3, size=16).shape
        torch.Size([4, 3, 3, 16, 16])
    """

    def __init__(
        self,
        root: str | os.PathLike | FrameSource,
        pool_size: int = 1024,
        size: int | Sequence[int] = 84,
        max_files: int | None = None,
        crop_scale: tuple[float, float] = (0.3, 1.0),
        seed: int = 0,
    ) -> None:
        if not isinstance(pool_size, int) or pool_size <= 0:
            raise ValueError(f"pool_size must be an int > 0, got {pool_size!r}")
        if not (0 < crop_scale[0] <= crop_scale[1] <= 1):
            raise ValueError(f"crop_scale must satisfy 0 < low <= high <= 1, got {crop_scale!r}")
        frames = root if isinstance(root, FrameSource) else FrameSource.images(root)
        if not frames.is_still:
            raise ValueError(f"ImageFolderBackground needs still images, got a source of {frames.kind}")
        hw = as_size(size)
        rng = np.random.default_rng(seed)
        max_files = pool_size if max_files is None else max_files
        if len(frames) > max_files:
            frames = frames.subset(sorted(rng.choice(len(frames), size=max_files, replace=False)))
        decoded = frames.decode_all()
        images = [clip[0] for _, clip in decoded]
        pool = np.empty((pool_size, hw[0], hw[1], 3), np.uint8)
        order = np.arange(pool_size) % len(images)  # every image used, round robin
        for i, j in enumerate(order):
            pool[i] = random_crop_resize(images[j], hw, rng, crop_scale)
        self.frames = frames
        self.root = frames.root
        self.num_files = len(images)
        super().__init__(torch.from_numpy(pool).permute(0, 3, 1, 2).contiguous())


class SkimageBackground(ImageFolderBackground):
    """The default background: the training half of the real photographs shipped inside scikit-image
    (:data:`~torchrl_pqda.media.SKIMAGE_TRAIN_PHOTOS`).

    No download: the files are part of the ``scikit-image`` wheel (``skimage/data``). Random crops of the 11
    training photographs (people, objects, textures, sky, space) fill a pool of ``pool_size`` frames. A
    stand-in for Places365 (24 GB, the paper's choice) that keeps the default run on natural images. The other
    photographs (:data:`~torchrl_pqda.media.SKIMAGE_TEST_PHOTOS`) are held out: they are the video looks'
    embedded test videos, so a run with both defaults never evaluates on a training background.

    Args:
        pool_size: number of crops in the pool.
        size: ``(H, W)`` of the pool.
        crop_scale: crop side range (smaller crops = more variety out of few photographs).
        seed: seed of the crops.

    Examples:
        >>> src = SkimageBackground(pool_size=32, size=84)
        >>> src.sample(2, num_frames=3).shape
        torch.Size([2, 3, 3, 84, 84])
    """

    def __init__(
        self,
        pool_size: int = 1024,
        size: int | Sequence[int] = 84,
        crop_scale: tuple[float, float] = (0.2, 1.0),
        seed: int = 0,
    ) -> None:
        photos = FrameSource.skimage_photos(SKIMAGE_TRAIN_PHOTOS)
        super().__init__(photos, pool_size, size, max_files=len(photos), crop_scale=crop_scale, seed=seed)


class VideoFolderBackground(BackgroundSource):
    """Video backgrounds from a folder of clips (DMC-GB's ``video{i}.mp4`` layout, any OpenCV-readable video).

    Every clip is decoded once with OpenCV, resized to ``size``, and kept as a uint8 frame pool. A sample draws a
    clip and a start frame and returns ``num_frames`` consecutive frames (a stacked observation's background
    advances one frame per stacked frame).

    Args:
        root: folder of videos, one video file, or a clip :class:`~torchrl_pqda.media.FrameSource` (videos or
            DAVIS-style frame folders).
        size: ``(H, W)`` of the pool.
        max_frames: at most this many frames decoded per clip (memory: 500 frames at 84x84 are 10.6 MB).
        max_videos: at most this many clips (the first ones in natural order), ``None`` for all.

    Attributes:
        frames: the :class:`~torchrl_pqda.media.FrameSource` of the clips that were decoded.

    Raises:
        FileNotFoundError: ``root`` does not exist.
        ValueError: no video under ``root``, or none decodes (a few undecodable clips are skipped with a warning).

    Examples:
        >>> import tempfile, os, cv2, numpy as np
        >>> d = tempfile.mkdtemp()
        >>> w = cv2.VideoWriter(os.path.join(d, "video0.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 25, (32, 32))
        >>> for i in range(6):
        ...     _ = w.write(np.full((32, 32, 3), 40 * i, np.uint8))
        >>> w.release()
        >>> src = VideoFolderBackground(d, size=16)
        >>> src.sample(2, num_frames=3).shape
        torch.Size([2, 3, 3, 16, 16])
    """

    def __init__(
        self,
        root: str | os.PathLike | FrameSource,
        size: int | Sequence[int] = 84,
        max_frames: int | None = None,
        max_videos: int | None = None,
    ) -> None:
        frames = root if isinstance(root, FrameSource) else FrameSource.videos(root)
        if frames.is_still:
            raise ValueError("VideoFolderBackground needs clips (videos or frame folders), got still images")
        if max_videos is not None:
            frames = frames.subset(range(min(max_videos, len(frames))))
        clips = [clip for _, clip in frames.decode_all(size=as_size(size), max_frames=max_frames)]
        self.frames = frames
        self.root = frames.root
        self.num_files = len(clips)
        pool = torch.from_numpy(np.concatenate(clips)).permute(0, 3, 1, 2).contiguous()
        super().__init__(pool, clip_lengths=[len(c) for c in clips])


def default_background(pool_size: int = 1024, size: int | Sequence[int] = 84, seed: int = 0) -> SkimageBackground:
    """The embedded default background source (:class:`SkimageBackground`).

    Examples:
        >>> default_background(pool_size=8).sample(1, 3).shape
        torch.Size([1, 3, 3, 84, 84])
    """
    return SkimageBackground(pool_size=pool_size, size=size, seed=seed)


def background_frames(
    kind_or_path: Literal["skimage"] | str | os.PathLike | FrameSource | BackgroundSource | None,
    clips: bool = False,
) -> FrameSource | None:
    """The files a background value of :func:`make_background` reads, listed, not decoded (``None`` for none).

    A folder is a video folder when it holds a video file, else an image tree (searched recursively); with
    ``clips`` it is read as clips: its videos, else its DAVIS-style frame folders (the augmentations'
    ``motion="video"``).

    What a run's augmentation trains on, compared with what its evaluation shows before anything is built
    (:func:`torchrl_pqda.evaluation.sources.check_disjoint`).

    Raises:
        FileNotFoundError: a path that does not exist (the message names it and the accepted values).
        ValueError: a file that is not a video, or a folder with no image or video.

    Examples:
        >>> background_frames("skimage").describe()  # doctest: +ELLIPSIS
        '11 scikit-image photographs (astronaut, brick, ...)'
    """
    if kind_or_path is None or isinstance(kind_or_path, FrameSource):
        return kind_or_path
    if isinstance(kind_or_path, BackgroundSource):
        return getattr(kind_or_path, "frames", None)
    if isinstance(kind_or_path, str) and kind_or_path.lower() in ("skimage", "default"):
        return FrameSource.skimage_photos(SKIMAGE_TRAIN_PHOTOS)
    path = Path(os.path.expanduser(str(kind_or_path)))
    if path.is_file():
        if path.suffix.lower() in VIDEO_EXTENSIONS:
            return FrameSource.videos(path)
        raise ValueError(f"background {str(path)!r} is a file but not a video ({', '.join(VIDEO_EXTENSIONS)})")
    if not path.is_dir():
        raise FileNotFoundError(
            f"background {str(kind_or_path)!r}: expected 'skimage', a folder of images or videos, or a video file"
        )
    if clips:
        return FrameSource.clips(path)
    return FrameSource.videos(path) if list_videos(path) else FrameSource.images(path)


#: A clip folder with more clips is streamed (:class:`~torchrl_pqda.data.streaming.StreamingVideoBackground`, this
#: many decoded at once); a smaller one is decoded whole at start (DMC-GB's video_easy: 10 clips).
STREAM_CLIPS = 16


def make_background(
    kind_or_path: Literal["skimage"] | str | os.PathLike | FrameSource | BackgroundSource = "skimage",
    size: int | Sequence[int] = 84,
    pool_size: int = 1024,
    max_frames: int | None = None,
    seed: int = 0,
    clips: bool = False,
) -> BackgroundSource:
    """Builds a background source from a config value.

    Args:
        kind_or_path: ``"skimage"`` (default: scikit-image's training photographs), a folder of images (one with
            more files than ``pool_size`` is streamed: :class:`~torchrl_pqda.data.streaming.StreamingImageBackground`,
            fresh images every batch, ``pool_size`` a batch; a smaller one is decoded once into a pool), a folder
            of videos (detected: a folder holding any :data:`~torchrl_pqda.media.VIDEO_EXTENSIONS` file is a video
            folder; one with more than :data:`STREAM_CLIPS` clips is streamed through a cache of that many,
            :class:`~torchrl_pqda.data.streaming.StreamingVideoBackground`), a single video file, a :class:`~torchrl_pqda.media.FrameSource` (images become an image pool,
            clips a video pool), or an already built :class:`BackgroundSource` (returned as is).
        size: ``(H, W)`` of the pool (the observation size).
        pool_size: pool size for image sources.
        max_frames: frames per clip for video sources.
        seed: seed of image crops (and of a streamed clip folder's order).
        clips: read a folder as clips (see :func:`background_frames`).

    Raises:
        FileNotFoundError: a path that does not exist (the message names it and the accepted values).

    Examples:
        >>> make_background("skimage", pool_size=8)
        SkimageBackground(pool=8 x 3 x 84 x 84, images)
    """
    if isinstance(kind_or_path, BackgroundSource):
        return kind_or_path
    if isinstance(kind_or_path, str) and kind_or_path.lower() in ("skimage", "default"):
        return SkimageBackground(pool_size=pool_size, size=size, seed=seed)
    frames = background_frames(kind_or_path, clips=clips)
    if frames.is_still and len(frames) > pool_size:  # more files than a pool holds: fresh images every batch
        from torchrl_pqda.data.streaming import StreamingImageBackground

        return StreamingImageBackground(frames, size=size, batch=pool_size, seed=seed)
    if frames.is_still:
        return ImageFolderBackground(frames, pool_size=pool_size, size=size, seed=seed)
    if len(frames) > STREAM_CLIPS:  # more clips than are worth decoding at start: a refreshed cache of them
        from torchrl_pqda.data.streaming import StreamingVideoBackground

        return StreamingVideoBackground(frames, size=size, cache_clips=STREAM_CLIPS, max_frames=max_frames, seed=seed)
    return VideoFolderBackground(frames, size=size, max_frames=max_frames)


#: What a transform's ``background`` argument takes: a built source, a value for :func:`make_background`, or
#: ``None`` (no background).
BackgroundSpec = BackgroundSource | FrameSource | Literal["skimage"] | str | os.PathLike | None


class LazyBackground:
    """Holds a background source, or a config value to build one at the first batch's frame size.

    Thread-safe (prefetching buffers sample from several threads) and picklable (the lock is rebuilt).

    Args:
        spec: a :data:`BackgroundSpec`.
        pool_size: pool size when built from a config value.
        seed: seed of the pool's crops when built from a config value.
        clips: a folder is read as clips (videos, else DAVIS-style frame folders; for ``motion="video"``), not
            as an image tree (a folder of frame folders is both: Places365's and DAVIS's layouts are alike).

    Raises:
        TypeError: ``spec`` is none of those.

    Examples:
        >>> lazy = LazyBackground("skimage", pool_size=4, seed=0)
        >>> lazy.source is None, lazy.get((16, 16)).size
        (True, (16, 16))
    """

    def __init__(self, spec: BackgroundSpec, pool_size: int, seed: int, clips: bool = False) -> None:
        if spec is not None and not isinstance(spec, (BackgroundSource, FrameSource, str, os.PathLike)):
            raise TypeError(
                f"background must be a BackgroundSource, 'skimage', a folder/video path or None, got {spec!r}"
            )
        self.spec = spec
        self.pool_size = pool_size
        self.seed = seed
        self.clips = clips
        self.source = spec if isinstance(spec, BackgroundSource) else None
        self._lock = threading.Lock()

    def get(self, size: tuple[int, int]) -> BackgroundSource | None:
        """The source (built on the first call, at ``size``), or ``None`` when the spec is ``None``."""
        if self.spec is None:
            return None
        if self.source is None:
            with self._lock:
                if self.source is None:
                    self.source = make_background(self.spec, size=size, pool_size=self.pool_size, seed=self.seed,
                                                  clips=getattr(self, "clips", False))
        return self.source

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_lock")
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()
