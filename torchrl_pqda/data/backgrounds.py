"""Background sources for sampling-time augmentation (FBDA's ``b_t ~ D`` in eq. 3, overlay images).

Every source decodes its files **once**, at construction, into a uint8 tensor pool; sampling is an index gather on
that pool (no decode, no resize when the requested size equals the pool's). The common interface:

``source.sample(n, num_frames, size, generator=None, device=None) -> uint8 [n, num_frames, 3, H, W]``

- ``n`` samples, each with ``num_frames`` frames (one per stacked frame of an observation).
- An image source returns the same image for all ``num_frames`` frames of a sample (an expanded view, no copy);
  a video source returns ``num_frames`` *consecutive* frames of one clip from a random start (so a video
  background advances one frame per stacked frame, as in DMC-GB's video modes).
- ``size`` is ``(H, W)``; when it differs from the pool's ``size`` the drawn frames are resized (bilinear) on the
  fly, which costs time: build the source at the observation size.
- Random draws use ``generator`` (a CPU ``torch.Generator``; the transforms pass their own).

Implementations: :class:`ImageFolderBackground` (any tree of jpg/png, Places365's ``train`` layout included),
:class:`VideoFolderBackground` (DMC-GB's ``video{i}.mp4`` layout), :class:`SkimageBackground` (the real photographs
that scikit-image ships, the default: no download). :func:`make_background` picks one from a config string.

The decoding helpers (:func:`list_images`, :func:`load_image`, :func:`list_videos`, :func:`decode_video`,
:func:`random_crop_resize`) return plain numpy uint8 RGB arrays so env-side code can reuse them.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np
import torch
import torch.nn.functional as F

__all__ = [
    "IMAGE_EXTENSIONS",
    "SKIMAGE_PHOTOS",
    "VIDEO_EXTENSIONS",
    "BackgroundSource",
    "ImageFolderBackground",
    "SkimageBackground",
    "VideoFolderBackground",
    "decode_video",
    "default_background",
    "list_images",
    "list_videos",
    "load_image",
    "make_background",
    "random_crop_resize",
]

IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".webp", ".tif", ".tiff")
VIDEO_EXTENSIONS = (".mp4", ".avi", ".mov", ".mkv", ".webm")

#: The files of ``skimage/data`` that are real photographs (scenes, objects, textures, sky): the synthetic test
#: patterns (chessboard, color wheel, phantom, logo, horse silhouette, text pages) are left out on purpose.
SKIMAGE_PHOTOS = (
    "astronaut.png",
    "brick.png",
    "camera.png",
    "chelsea.png",
    "clock_motion.png",
    "coffee.png",
    "coins.png",
    "grass.png",
    "gravel.png",
    "hubble_deep_field.jpg",
    "ihc.png",
    "moon.png",
    "motorcycle_left.png",
    "motorcycle_right.png",
    "retina.jpg",
    "rocket.jpg",
)


def _size2(size: int | Sequence[int]) -> tuple[int, int]:
    if isinstance(size, int) and not isinstance(size, bool):
        size = (size, size)
    size = tuple(size)
    if len(size) != 2 or not all(isinstance(s, int) and s > 0 for s in size):
        raise ValueError(f"size must be an int > 0 or a pair (H, W) of them, got {size!r}")
    return size  # type: ignore[return-value]


# ------------------------------------------------------------------------------------------- decoding helpers
def list_images(root: str | os.PathLike) -> list[Path]:
    """All image files (:data:`IMAGE_EXTENSIONS`, case-insensitive) under ``root``, recursively, sorted.

    Places365's ``train`` layout (``root/a/airfield/00000001.jpg``) and flat folders both work.

    Raises:
        FileNotFoundError: ``root`` does not exist or is not a directory.

    Examples:
        >>> import tempfile
        >>> list_images(tempfile.mkdtemp())
        []
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"background folder {str(root)!r} does not exist or is not a directory")
    return sorted(p for p in root.rglob("*") if p.suffix.lower() in IMAGE_EXTENSIONS and p.is_file())


def list_videos(root: str | os.PathLike) -> list[Path]:
    """All video files (:data:`VIDEO_EXTENSIONS`) under ``root``, recursively, in natural order (video2 < video10).

    Examples:
        >>> import tempfile
        >>> list_videos(tempfile.mkdtemp())
        []
    """
    import re

    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"video folder {str(root)!r} does not exist or is not a directory")

    def natural(p: Path) -> list:
        return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(p))]

    return sorted((p for p in root.rglob("*") if p.suffix.lower() in VIDEO_EXTENSIONS and p.is_file()), key=natural)


def load_image(path: str | os.PathLike) -> np.ndarray:
    """Decodes an image file with OpenCV into a uint8 RGB array ``[H, W, 3]`` (grey images are replicated).

    Raises:
        ValueError: the file cannot be decoded (the message names the path).

    Examples:
        >>> import tempfile, os, cv2, numpy as np
        >>> p = os.path.join(tempfile.mkdtemp(), "a.png")
        >>> _ = cv2.imwrite(p, np.zeros((5, 7, 3), np.uint8))
        >>> load_image(p).shape
        (5, 7, 3)
    """
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None or img.size == 0:
        raise ValueError(f"cannot decode image {str(path)!r}")
    if img.dtype != np.uint8:  # 16-bit png/tif
        img = (img.astype(np.float32) / max(float(img.max()), 1.0) * 255.0).astype(np.uint8)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    elif img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    else:
        raise ValueError(f"image {str(path)!r} has {img.shape[2]} channels, expected 1, 3 or 4")
    return np.ascontiguousarray(img)


def decode_video(
    path: str | os.PathLike,
    size: int | Sequence[int] | None = None,
    max_frames: int | None = None,
) -> np.ndarray:
    """Decodes a video with OpenCV into a uint8 RGB array ``[T, H, W, 3]``, optionally resized to ``size``.

    Args:
        path: the video file.
        size: ``(H, W)`` (or an int) to resize every frame to (``cv2.INTER_AREA``); ``None`` keeps the native size.
        max_frames: stop after this many frames.

    Raises:
        ValueError: the file cannot be opened or yields no frame (the message names the path).

    Examples:
        >>> import tempfile, os, cv2, numpy as np
        >>> p = os.path.join(tempfile.mkdtemp(), "video0.mp4")
        >>> w = cv2.VideoWriter(p, cv2.VideoWriter_fourcc(*"mp4v"), 25, (32, 32))
        >>> for i in range(5):
        ...     _ = w.write(np.full((32, 32, 3), 50 * i, np.uint8))
        >>> w.release()
        >>> decode_video(p, size=16).shape
        (5, 16, 16, 3)
    """
    import cv2

    hw = None if size is None else _size2(size)
    cap = cv2.VideoCapture(str(path))
    frames = []
    try:
        if not cap.isOpened():
            raise ValueError(f"cannot open video {str(path)!r} (missing, unreadable, or not a video OpenCV decodes)")
        while max_frames is None or len(frames) < max_frames:
            ok, frame = cap.read()
            if not ok:
                break
            if hw is not None and frame.shape[:2] != hw:
                frame = cv2.resize(frame, (hw[1], hw[0]), interpolation=cv2.INTER_AREA)
            frames.append(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
    finally:
        cap.release()
    if not frames:
        raise ValueError(f"video {str(path)!r} decoded to 0 frames (corrupt, empty, or an unsupported codec)")
    return np.stack(frames)


def random_crop_resize(
    img: np.ndarray,
    size: int | Sequence[int],
    rng: np.random.Generator,
    scale: tuple[float, float] = (0.3, 1.0),
) -> np.ndarray:
    """A random crop of ``img`` (aspect ratio of ``size``, side a random fraction of the largest one) resized.

    Args:
        img: uint8 ``[H, W, 3]``.
        size: output ``(H, W)``.
        rng: numpy random generator.
        scale: range of the crop's side as a fraction of the largest crop of that aspect ratio that fits.

    Examples:
        >>> import numpy as np
        >>> random_crop_resize(np.zeros((100, 200, 3), np.uint8), 32, np.random.default_rng(0)).shape
        (32, 32, 3)
    """
    import cv2

    oh, ow = _size2(size)
    h, w = img.shape[:2]
    full = min(h / oh, w / ow)  # largest crop of the output's aspect ratio: (oh * full, ow * full)
    f = full * rng.uniform(*scale)
    ch, cw = max(1, min(h, round(oh * f))), max(1, min(w, round(ow * f)))
    y = int(rng.integers(0, h - ch + 1))
    x = int(rng.integers(0, w - cw + 1))
    crop = img[y : y + ch, x : x + cw]
    interp = cv2.INTER_AREA if ch >= oh else cv2.INTER_LINEAR
    return cv2.resize(crop, (ow, oh), interpolation=interp)


def _load_many(paths: Sequence[Path], root: str | os.PathLike, what: str) -> list[tuple[Path, np.ndarray]]:
    """Loads each path with ``load_image``; skips bad files with one warning; raises when none loads."""
    ok, bad = [], []
    for p in paths:
        try:
            ok.append((p, load_image(p)))
        except Exception as err:  # noqa: BLE001 - any decoder failure counts as an unreadable file
            bad.append((p, err))
    if not ok:
        raise ValueError(
            f"none of the {len(paths)} {what} under {str(root)!r} could be decoded (first: {bad[0][1]})"
        )
    if bad:
        warnings.warn(
            f"skipped {len(bad)} of {len(paths)} unreadable {what} under {str(root)!r} (first: {str(bad[0][0])!r})",
            RuntimeWarning,
            stacklevel=3,
        )
    return ok


# ------------------------------------------------------------------------------------------------- sources
class BackgroundSource:
    """A pool of uint8 background frames; see the module docstring for the :meth:`sample` contract.

    Subclasses fill ``self.pool`` (uint8 ``[N, 3, H, W]``) and, for videos, ``self.clip_starts`` /
    ``self.clip_lengths`` (int64 ``[num_clips]``: where each clip's frames lie in ``pool``). Without clips every
    pool entry is a still image.

    Args:
        pool: uint8 ``[N, 3, H, W]``.
        clip_lengths: for a video pool, the number of consecutive frames of each clip (summing to ``N``).

    Examples:
        >>> import torch
        >>> src = BackgroundSource(torch.zeros(4, 3, 8, 8, dtype=torch.uint8))
        >>> src.sample(2, num_frames=3, size=8).shape
        torch.Size([2, 3, 3, 8, 8])
    """

    def __init__(self, pool: torch.Tensor, clip_lengths: Sequence[int] | None = None) -> None:
        if not isinstance(pool, torch.Tensor) or pool.dtype != torch.uint8 or pool.ndim != 4 or pool.shape[1] != 3:
            desc = (pool.dtype, tuple(pool.shape)) if isinstance(pool, torch.Tensor) else type(pool).__name__
            raise ValueError(f"background pool must be a uint8 tensor [N, 3, H, W], got {desc}")
        if pool.shape[0] == 0:
            raise ValueError("background pool is empty")
        self.pool = pool.contiguous()
        if clip_lengths is not None:
            lengths = torch.as_tensor(list(clip_lengths), dtype=torch.int64)
            if lengths.sum().item() != pool.shape[0] or (lengths <= 0).any():
                raise ValueError(f"clip_lengths {lengths.tolist()} must be > 0 and sum to the pool size {pool.shape[0]}")
            self.clip_lengths = lengths
            self.clip_starts = torch.cumsum(lengths, 0) - lengths
        else:
            self.clip_lengths = None
            self.clip_starts = None

    @property
    def size(self) -> tuple[int, int]:
        """``(H, W)`` of the pool."""
        return tuple(self.pool.shape[-2:])  # type: ignore[return-value]

    @property
    def is_video(self) -> bool:
        """Whether consecutive frames of a sample come from consecutive video frames."""
        return self.clip_lengths is not None

    def __len__(self) -> int:
        return self.pool.shape[0]

    def to(self, device: torch.device | str) -> BackgroundSource:
        """Moves the pool to ``device`` (so sampling on a GPU batch needs no host-to-device copy). In place."""
        self.pool = self.pool.to(device)
        return self

    def sample_indices(self, n: int, num_frames: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """Pool indices ``[n, num_frames]`` (int64, CPU): a still image repeated, or consecutive video frames."""
        if self.clip_lengths is None:
            idx = torch.randint(0, len(self), (n,), generator=generator)
            return idx[:, None].expand(n, num_frames)
        clip = torch.randint(0, len(self.clip_lengths), (n,), generator=generator)
        length = self.clip_lengths[clip]
        # a random start with room for num_frames consecutive frames (wrapping only for clips shorter than that)
        room = (length - num_frames + 1).clamp(min=1)
        start = (torch.rand(n, generator=generator) * room).long()
        offs = (start[:, None] + torch.arange(num_frames)[None, :]) % length[:, None]
        return self.clip_starts[clip][:, None] + offs

    def sample(
        self,
        n: int,
        num_frames: int = 1,
        size: int | Sequence[int] | None = None,
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
    ) -> torch.Tensor:
        """Draws ``n`` backgrounds of ``num_frames`` frames: uint8 ``[n, num_frames, 3, H, W]``.

        Args:
            n: number of samples.
            num_frames: frames per sample (the observation's frame stack).
            size: ``(H, W)``; ``None`` is the pool's size (no resize).
            generator: CPU ``torch.Generator`` for the draw.
            device: device of the result; ``None`` is the pool's.
        """
        return self.take(self.sample_indices(n, num_frames, generator), size, device)

    def take(
        self,
        idx: torch.Tensor,
        size: int | Sequence[int] | None = None,
        device: torch.device | str | None = None,
    ) -> torch.Tensor:
        """The pool frames at ``idx`` (``[n, num_frames]``, from :meth:`sample_indices`): uint8 ``[n, T, 3, H, W]``.

        Splitting :meth:`sample` into a (locked, cheap) index draw and this gather lets a transform shared by
        prefetch threads hold its generator lock only for the draw.
        """
        n, num_frames = idx.shape
        if self.clip_lengths is None and bool((idx == idx[:, :1]).all()):
            # a still image per sample: gather once, expand over the frames (no copy)
            out = self.pool[idx[:, 0].to(self.pool.device)][:, None].expand(n, num_frames, *self.pool.shape[1:])
        else:
            out = self.pool[idx.reshape(-1).to(self.pool.device)].view(n, num_frames, *self.pool.shape[1:])
        hw = self.size if size is None else _size2(size)
        if hw != self.size:
            flat = out.reshape(n * num_frames, 3, *self.size).float()
            flat = F.interpolate(flat, size=hw, mode="bilinear", align_corners=False, antialias=True)
            out = flat.round_().clamp_(0, 255).to(torch.uint8).view(n, num_frames, 3, *hw)
        if device is not None:
            out = out.to(device)
        return out

    def __repr__(self) -> str:
        kind = f"{len(self.clip_lengths)} clips" if self.is_video else "images"
        return f"{type(self).__name__}(pool={len(self)} x 3 x {self.size[0]} x {self.size[1]}, {kind})"


class ImageFolderBackground(BackgroundSource):
    """Natural images from a folder tree (any jpg/png/...; Places365's ``train`` layout included).

    At construction, up to ``max_files`` files (a seeded random subset when there are more) are decoded once
    with OpenCV and cut into ``pool_size`` random crops resized to ``size`` (several crops per image when there
    are fewer images than ``pool_size``). Sampling draws from that uint8 pool: no decode.

    Args:
        root: folder to search recursively.
        pool_size: number of crops in the pool (memory: ``pool_size * 3 * H * W`` bytes; 4096 at 84x84 is 87 MB).
        size: ``(H, W)`` of the pool (use the observation size).
        max_files: at most this many files are decoded (defaults to ``pool_size``).
        crop_scale: side of each crop as a fraction of the largest crop that fits (see :func:`random_crop_resize`).
        seed: seed of the file subset and the crops.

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
        root: str | os.PathLike,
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
        self.root = Path(root)
        hw = _size2(size)
        files = list_images(self.root)
        if not files:
            raise ValueError(
                f"no image file ({', '.join(IMAGE_EXTENSIONS)}) under background folder {str(self.root)!r}"
            )
        rng = np.random.default_rng(seed)
        max_files = pool_size if max_files is None else max_files
        if len(files) > max_files:
            files = [files[i] for i in sorted(rng.choice(len(files), size=max_files, replace=False))]
        images = [img for _, img in _load_many(files, self.root, "image files")]
        pool = np.empty((pool_size, hw[0], hw[1], 3), np.uint8)
        order = np.arange(pool_size) % len(images)  # every image used, round robin
        for i, j in enumerate(order):
            pool[i] = random_crop_resize(images[j], hw, rng, crop_scale)
        self.num_files = len(images)
        super().__init__(torch.from_numpy(pool).permute(0, 3, 1, 2).contiguous())


class SkimageBackground(ImageFolderBackground):
    """The default background: the real photographs shipped inside scikit-image (:data:`SKIMAGE_PHOTOS`).

    No download: the files are part of the ``scikit-image`` wheel (``skimage/data``). Random crops of the
    16 photographs (people, animals, objects, textures, sky, space) fill a pool of ``pool_size`` frames. A
    stand-in for Places365 (24 GB, the paper's choice) that keeps the default run on natural images.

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
        import skimage

        data_dir = Path(skimage.__file__).parent / "data"
        files = [data_dir / f for f in SKIMAGE_PHOTOS if (data_dir / f).is_file()]
        if not files:
            raise FileNotFoundError(f"no scikit-image photograph found in {str(data_dir)!r}")
        hw = _size2(size)
        rng = np.random.default_rng(seed)
        images = [img for _, img in _load_many(files, data_dir, "scikit-image photographs")]
        pool = np.empty((pool_size, hw[0], hw[1], 3), np.uint8)
        for i in range(pool_size):
            pool[i] = random_crop_resize(images[i % len(images)], hw, rng, crop_scale)
        self.root = data_dir
        self.num_files = len(images)
        BackgroundSource.__init__(self, torch.from_numpy(pool).permute(0, 3, 1, 2).contiguous())


class VideoFolderBackground(BackgroundSource):
    """Video backgrounds from a folder of clips (DMC-GB's ``video{i}.mp4`` layout, any OpenCV-readable video).

    Every clip is decoded once with OpenCV, resized to ``size``, and kept as a uint8 frame pool. A sample draws a
    clip and a start frame and returns ``num_frames`` consecutive frames (a stacked observation's background
    advances one frame per stacked frame).

    Args:
        root: folder of videos, or one video file.
        size: ``(H, W)`` of the pool.
        max_frames: at most this many frames decoded per clip (memory: 500 frames at 84x84 are 10.6 MB).
        max_videos: at most this many clips (the first ones in natural order), ``None`` for all.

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
        root: str | os.PathLike,
        size: int | Sequence[int] = 84,
        max_frames: int | None = None,
        max_videos: int | None = None,
    ) -> None:
        self.root = Path(root)
        hw = _size2(size)
        if self.root.is_file():
            files = [self.root]
        else:
            files = list_videos(self.root)
            if not files:
                raise ValueError(
                    f"no video file ({', '.join(VIDEO_EXTENSIONS)}) under video folder {str(self.root)!r}"
                )
        if max_videos is not None:
            files = files[:max_videos]
        clips, bad = [], []
        for p in files:
            try:
                clips.append(decode_video(p, size=hw, max_frames=max_frames))
            except ValueError as err:
                bad.append((p, err))
        if not clips:
            raise ValueError(f"none of the {len(files)} videos under {str(self.root)!r} decodes (first: {bad[0][1]})")
        if bad:
            warnings.warn(
                f"skipped {len(bad)} of {len(files)} undecodable videos under {str(self.root)!r} "
                f"(first: {str(bad[0][0])!r})",
                RuntimeWarning,
                stacklevel=2,
            )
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


def make_background(
    kind_or_path: Literal["skimage"] | str | os.PathLike | BackgroundSource = "skimage",
    size: int | Sequence[int] = 84,
    pool_size: int = 1024,
    max_frames: int | None = None,
    seed: int = 0,
) -> BackgroundSource:
    """Builds a background source from a config value.

    Args:
        kind_or_path: ``"skimage"`` (default: scikit-image's photographs), a folder of images, a folder of videos
            (detected: a folder holding any :data:`VIDEO_EXTENSIONS` file is a video folder), a single video file,
            or an already built :class:`BackgroundSource` (returned as is).
        size: ``(H, W)`` of the pool (the observation size).
        pool_size: pool size for image sources.
        max_frames: frames per clip for video sources.
        seed: seed of image crops.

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
    path = Path(os.path.expanduser(str(kind_or_path)))
    if path.is_file():
        if path.suffix.lower() in VIDEO_EXTENSIONS:
            return VideoFolderBackground(path, size=size, max_frames=max_frames)
        raise ValueError(f"background {str(path)!r} is a file but not a video ({', '.join(VIDEO_EXTENSIONS)})")
    if not path.is_dir():
        raise FileNotFoundError(
            f"background {str(kind_or_path)!r}: expected 'skimage', a folder of images or videos, or a video file"
        )
    if list_videos(path):
        return VideoFolderBackground(path, size=size, max_frames=max_frames)
    return ImageFolderBackground(path, pool_size=pool_size, size=size, seed=seed)
