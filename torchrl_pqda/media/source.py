"""One frame-source abstraction: an ordered list of media items of one kind, and how each decodes into frames.

A :class:`FrameSource` is what both users of backgrounds wrap: the sampling-side pools
(:mod:`torchrl_pqda.data.backgrounds`, which decode every item once into a tensor pool) and the env-side video
looks (:class:`~torchrl_pqda.media.clips.VideoClips`, which decode one clip at a time as episodes need them).
It knows its files (:attr:`FrameSource.items`), so two sources can be compared (which photos a training pool
and a test look share) or cut into subsets, and it decodes any item to the same ``[T, H, W, 3]`` uint8 shape:

- ``"images"``: each item is a still image (``T = 1``, native size unless a size is asked for);
- ``"videos"``: each item is a video file (DMC-GB's ``video{i}.mp4``, any OpenCV-readable video);
- ``"frames"``: each item is a DAVIS-style folder of frame images (``JPEGImages/480p/<clip>/00000.jpg``).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Literal

import numpy as np

from torchrl_pqda.media.files import (
    IMAGE_EXTENSIONS,
    VIDEO_EXTENSIONS,
    as_size,
    decode_frame_folder,
    decode_video,
    list_frame_folders,
    list_images,
    list_videos,
    load_image,
)

__all__ = ["SKIMAGE_PHOTOS", "SKIMAGE_TEST_PHOTOS", "SKIMAGE_TRAIN_PHOTOS", "FrameSource", "Kind"]

Kind = Literal["images", "videos", "frames"]

#: The files of ``skimage/data`` that are real photographs (scenes, objects, textures, sky): the synthetic test
#: patterns (chessboard, color wheel, phantom, logo, horse silhouette, text pages) are left out on purpose. They
#: are split in two disjoint sets: the embedded *training* backgrounds of the augmentations
#: (:data:`SKIMAGE_TRAIN_PHOTOS`) and the embedded *test* videos of the video looks (:data:`SKIMAGE_TEST_PHOTOS`),
#: so that an evaluation without a video folder never shows a photograph an augmentation trained on. The two
#: motorcycle photographs are one stereo pair (nearly the same picture): they stay on one side.
SKIMAGE_TRAIN_PHOTOS = (
    "astronaut.png",
    "brick.png",
    "camera.png",
    "clock_motion.png",
    "coins.png",
    "grass.png",
    "hubble_deep_field.jpg",
    "ihc.png",
    "moon.png",
    "motorcycle_left.png",
    "motorcycle_right.png",
)
#: The held-out photographs: the embedded default of the video looks (people, animals, objects, a texture).
SKIMAGE_TEST_PHOTOS = (
    "chelsea.png",
    "coffee.png",
    "gravel.png",
    "retina.jpg",
    "rocket.jpg",
)
#: Every photograph of both sets.
SKIMAGE_PHOTOS = tuple(sorted(SKIMAGE_TRAIN_PHOTOS + SKIMAGE_TEST_PHOTOS))


@dataclasses.dataclass(frozen=True)
class FrameSource:
    """An ordered, non-empty tuple of media items of one kind, decodable into uint8 ``[T, H, W, 3]`` frames.

    Build one with :meth:`images`, :meth:`videos`, :meth:`frame_folders`, :meth:`clips` (videos, else frame
    folders) or :meth:`skimage_photos`; cut it with :meth:`subset`. Frozen and picklable (it holds paths only).

    Args:
        kind: ``"images"``, ``"videos"`` or ``"frames"`` (see the module docstring).
        items: the files (or frame folders), in the order clip indices refer to.
        root: where they were found (error messages name it).
        what: how messages name the items (``"image files"``, ``"videos"``, ...).

    Examples:
        >>> src = FrameSource.skimage_photos()
        >>> src.kind, len(src), src.decode(0).shape
        ('images', 16, (1, 512, 512, 3))
        >>> len(src.subset([0, 2]))
        2
    """

    kind: Kind
    items: tuple[Path, ...]
    root: Path
    what: str = "files"

    def __post_init__(self) -> None:
        if self.kind not in ("images", "videos", "frames"):
            raise ValueError(f"kind must be 'images', 'videos' or 'frames', got {self.kind!r}")
        if not self.items:
            raise ValueError(f"a frame source needs at least one item ({self.what} under {str(self.root)!r})")

    # ------------------------------------------------------------------------------------------ constructors
    @classmethod
    def images(cls, root: str | os.PathLike) -> FrameSource:
        """Every image under ``root`` (recursively, sorted; Places365's ``train`` layout included).

        Raises:
            FileNotFoundError: ``root`` is not a folder.
            ValueError: it holds no image file.
        """
        root = Path(os.path.expanduser(str(root)))
        files = list_images(root)
        if not files:
            raise ValueError(f"no image file ({', '.join(IMAGE_EXTENSIONS)}) under image folder {str(root)!r}")
        return cls("images", tuple(files), root, "image files")

    @classmethod
    def videos(cls, root: str | os.PathLike) -> FrameSource:
        """Every video under ``root`` in natural order (``video2`` before ``video10``), or ``root`` itself if it
        is a video file.

        Raises:
            FileNotFoundError: ``root`` is neither a folder nor a file.
            ValueError: the folder holds no video file.
        """
        root = Path(os.path.expanduser(str(root)))
        files = [root] if root.is_file() else list_videos(root)
        if not files:
            raise ValueError(f"no video file ({', '.join(VIDEO_EXTENSIONS)}) under video folder {str(root)!r}")
        return cls("videos", tuple(files), root, "videos")

    @classmethod
    def frame_folders(cls, root: str | os.PathLike) -> FrameSource:
        """Every DAVIS-style frame folder under ``root`` (a folder that directly holds images is one clip)."""
        root = Path(os.path.expanduser(str(root)))
        folders = list_frame_folders(root)
        if not folders:
            raise ValueError(f"no frame folder (a folder of {', '.join(IMAGE_EXTENSIONS)}) under {str(root)!r}")
        return cls("frames", tuple(folders), root, "frame folders")

    @classmethod
    def clips(cls, root: str | os.PathLike) -> FrameSource:
        """The clips of a video folder: its videos if it has any, else its DAVIS-style frame folders.

        Raises:
            FileNotFoundError: ``root`` is not a folder.
            ValueError: it holds neither (the message names the path).
        """
        root = Path(os.path.expanduser(str(root)))
        if list_videos(root):
            return cls.videos(root)
        if list_frame_folders(root):
            return cls.frame_folders(root)
        raise ValueError(
            f"no readable video under {str(root)!r}: expected video files (video0.mp4, ...) "
            f"or a DAVIS-style folder of frame folders"
        )

    @classmethod
    def skimage_photos(cls, names: Iterable[str] = SKIMAGE_PHOTOS) -> FrameSource:
        """The real photographs that ship inside the scikit-image wheel (``skimage/data``; no download).

        Args:
            names: which files of ``skimage/data`` (default :data:`SKIMAGE_PHOTOS`); those missing from the
                installed version are left out.

        Raises:
            FileNotFoundError: none of ``names`` is there.
        """
        import skimage

        data_dir = Path(skimage.__file__).parent / "data"
        files = tuple(data_dir / f for f in names if (data_dir / f).is_file())
        if not files:
            raise FileNotFoundError(f"no scikit-image photograph found in {str(data_dir)!r}")
        return cls("images", files, data_dir, "scikit-image photographs")

    def subset(self, indices: Iterable[int]) -> FrameSource:
        """The items at ``indices`` (in that order), as a source of the same kind."""
        return dataclasses.replace(self, items=tuple(self.items[int(i)] for i in indices))

    # ------------------------------------------------------------------------------------------ comparison
    def files(self) -> tuple[Path, ...]:
        """The files behind the items: each image or video file, and every image of each frame folder."""
        if self.kind != "frames":
            return self.items
        return tuple(f for folder in self.items for f in list_images(folder))

    def shared_with(self, other: FrameSource) -> list[Path]:
        """This source's files that ``other`` holds too: the same file (same resolved path) or a copy of it
        (same extension, size and bytes). How an evaluation source is checked against a training one.

        Only files whose extension and size match one of ``other``'s are read, so comparing a folder of videos
        with a large image dataset stats no image and hashes nothing.

        Examples:
            >>> from torchrl_pqda.media import SKIMAGE_TEST_PHOTOS, SKIMAGE_TRAIN_PHOTOS
            >>> train = FrameSource.skimage_photos(SKIMAGE_TRAIN_PHOTOS)
            >>> train.shared_with(FrameSource.skimage_photos(SKIMAGE_TEST_PHOTOS))
            []
            >>> [p.name for p in train.shared_with(FrameSource.skimage_photos(["moon.png", "coffee.png"]))]
            ['moon.png']
        """
        mine, theirs = self.files(), other.files()
        resolved = {f.resolve() for f in theirs}
        suffixes = {f.suffix.lower() for f in mine}
        candidates: dict[tuple[str, int], list[Path]] = {}  # (extension, size) -> other's files
        for f in theirs:
            if f.suffix.lower() in suffixes:
                candidates.setdefault((f.suffix.lower(), f.stat().st_size), []).append(f)
        shared = []
        for f in mine:
            copies = () if f.resolve() in resolved else candidates.get((f.suffix.lower(), f.stat().st_size), ())
            if f.resolve() in resolved or any(_digest(c) == _digest(f) for c in copies):
                shared.append(f)
        return shared

    def describe(self) -> str:
        """One line for a results table: where the items are and how many (names, when there are few).

        Examples:
            >>> from torchrl_pqda.media import SKIMAGE_TEST_PHOTOS
            >>> FrameSource.skimage_photos(SKIMAGE_TEST_PHOTOS).describe()
            '5 scikit-image photographs (chelsea, coffee, gravel, retina, rocket)'
        """
        if self.what == "scikit-image photographs":
            return f"{len(self)} {self.what} ({', '.join(p.stem for p in self.items)})"
        return f"{self.root}: {len(self)} {self.what}"

    # ------------------------------------------------------------------------------------------------ decode
    def __len__(self) -> int:
        return len(self.items)

    @property
    def is_still(self) -> bool:
        """Whether every item is one still image (``kind == "images"``)."""
        return self.kind == "images"

    def decode(
        self, index: int, size: int | Sequence[int] | None = None, max_frames: int | None = None
    ) -> np.ndarray:
        """Item ``index`` as uint8 ``[T, H, W, 3]`` (``T = 1`` for an image), resized to ``size`` if given.

        Raises:
            ValueError: the item does not decode (the message names its path).
        """
        item = self.items[index]
        if self.kind == "videos":
            return decode_video(item, size=size, max_frames=max_frames)
        if self.kind == "frames":
            return decode_frame_folder(item, size=size, max_frames=max_frames)
        img = load_image(item)
        if size is not None and img.shape[:2] != as_size(size):
            import cv2

            h, w = as_size(size)
            img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
        return img[None]

    def decode_all(
        self, size: int | Sequence[int] | None = None, max_frames: int | None = None
    ) -> list[tuple[Path, np.ndarray]]:
        """Every item that decodes, with its path; undecodable ones are skipped with one warning that counts them.

        Raises:
            ValueError: none decodes (the message names the folder and the first error).
        """
        ok, bad = [], []
        for i, item in enumerate(self.items):
            try:
                ok.append((item, self.decode(i, size, max_frames)))
            except Exception as err:  # noqa: BLE001 - any decoder failure counts as an unreadable file
                bad.append((item, err))
        if not ok:
            raise ValueError(
                f"none of the {len(self)} {self.what} under {str(self.root)!r} could be decoded (first: {bad[0][1]})"
            )
        if bad:
            warnings.warn(
                f"skipped {len(bad)} of {len(self)} unreadable {self.what} under {str(self.root)!r} "
                f"(first: {str(bad[0][0])!r})",
                RuntimeWarning,
                stacklevel=3,
            )
        return ok


@functools.lru_cache(maxsize=4096)
def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
