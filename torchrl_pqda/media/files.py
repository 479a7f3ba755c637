"""Listing and decoding media files into uint8 RGB numpy arrays: images, videos, DAVIS-style frame folders.

Everything here returns plain numpy (``[H, W, 3]`` for an image, ``[T, H, W, 3]`` for a clip) and knows nothing
of environments or replay buffers: the env-side video looks and the sampling-side background pools both read
their files through :class:`~torchrl_pqda.media.source.FrameSource`, which uses these helpers.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = [
    "IMAGE_EXTENSIONS",
    "VIDEO_EXTENSIONS",
    "as_size",
    "decode_frame_folder",
    "decode_video",
    "list_frame_folders",
    "list_images",
    "list_videos",
    "load_image",
    "random_crop_resize",
]

IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".webp", ".tif", ".tiff")
VIDEO_EXTENSIONS = (".mp4", ".avi", ".mov", ".mkv", ".webm")


def as_size(size: int | Sequence[int]) -> tuple[int, int]:
    """``(H, W)`` from an int or a pair, refusing anything else.

    Examples:
        >>> as_size(84), as_size((64, 96))
        ((84, 84), (64, 96))
    """
    if isinstance(size, int) and not isinstance(size, bool):
        size = (size, size)
    size = tuple(size)
    if len(size) != 2 or not all(isinstance(s, int) and s > 0 for s in size):
        raise ValueError(f"size must be an int > 0 or a pair (H, W) of them, got {size!r}")
    return size  # type: ignore[return-value]


def _folder(root: str | os.PathLike, what: str) -> Path:
    root = Path(os.path.expanduser(str(root)))
    if not root.is_dir():
        raise FileNotFoundError(f"{what} {str(root)!r} does not exist or is not a directory")
    return root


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
    root = _folder(root, "image folder")
    return sorted(p for p in root.rglob("*") if p.suffix.lower() in IMAGE_EXTENSIONS and p.is_file())


def list_videos(root: str | os.PathLike) -> list[Path]:
    """All video files (:data:`VIDEO_EXTENSIONS`) under ``root``, recursively, in natural order (video2 < video10).

    Raises:
        FileNotFoundError: ``root`` does not exist or is not a directory.

    Examples:
        >>> import tempfile
        >>> list_videos(tempfile.mkdtemp())
        []
    """
    root = _folder(root, "video folder")

    def natural(p: Path) -> list:
        return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(p))]

    return sorted((p for p in root.rglob("*") if p.suffix.lower() in VIDEO_EXTENSIONS and p.is_file()), key=natural)


def list_frame_folders(root: str | os.PathLike) -> list[Path]:
    """DAVIS-style layout (``JPEGImages/480p/<clip>/00000.jpg``): every folder under ``root`` (itself included)
    that directly holds image files is one clip; sorted.

    Examples:
        >>> import tempfile
        >>> list_frame_folders(tempfile.mkdtemp())
        []
    """
    return sorted({p.parent for p in list_images(root)})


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
    if img.dtype != np.uint8:  # 16-bit png/tif, float exr/tif: scaled by their maximum, into [0, 255]
        x = np.nan_to_num(img.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0).clip(min=0.0)
        img = (x / max(float(x.max()), 1.0) * 255.0).round().clip(0, 255).astype(np.uint8)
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

    hw = None if size is None else as_size(size)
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


def decode_frame_folder(
    folder: str | os.PathLike,
    size: int | Sequence[int] | None = None,
    max_frames: int | None = None,
) -> np.ndarray:
    """The frames of a DAVIS-style clip folder (its images in sorted name order) as uint8 ``[T, H, W, 3]``.

    Args:
        folder: a folder of frame images (``00000.jpg``, ``00001.jpg``, ...).
        size: ``(H, W)`` to resize every frame to (``cv2.INTER_AREA``); ``None`` keeps the native size (the
            frames must then share one size).
        max_frames: keep the first this many frames.

    Raises:
        ValueError: no image in the folder, or one that does not decode (the message names the path).

    Examples:
        >>> import tempfile, os, cv2, numpy as np
        >>> d = tempfile.mkdtemp()
        >>> for i in range(3):
        ...     _ = cv2.imwrite(os.path.join(d, f"{i:05d}.jpg"), np.full((20, 30, 3), 60 * i, np.uint8))
        >>> decode_frame_folder(d, size=(8, 12)).shape
        (3, 8, 12, 3)
    """
    import cv2

    files = list_images(folder)[:max_frames]
    if not files:
        raise ValueError(f"frame folder {str(folder)!r} holds no image ({', '.join(IMAGE_EXTENSIONS)})")
    frames = [load_image(f) for f in files]
    if size is not None:
        h, w = as_size(size)
        frames = [cv2.resize(f, (w, h), interpolation=cv2.INTER_AREA) for f in frames]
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

    oh, ow = as_size(size)
    h, w = img.shape[:2]
    full = min(h / oh, w / ow)  # largest crop of the output's aspect ratio: (oh * full, ow * full)
    f = full * rng.uniform(*scale)
    ch, cw = max(1, min(h, round(oh * f))), max(1, min(w, round(ow * f)))
    y = int(rng.integers(0, h - ch + 1))
    x = int(rng.integers(0, w - cw + 1))
    crop = img[y : y + ch, x : x + cw]
    interp = cv2.INTER_AREA if ch >= oh else cv2.INTER_LINEAR
    return cv2.resize(crop, (ow, oh), interpolation=interp)
