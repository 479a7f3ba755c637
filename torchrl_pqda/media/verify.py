"""Checking a media folder before a run relies on it: how many items, whether each decodes, at what frame size.

``python -m torchrl_pqda.media.verify images PATH`` (a tree of images: Places365's ``train`` layout) or
``python -m torchrl_pqda.media.verify clips PATH`` (videos, or DAVIS-style frame folders) prints what it found and
exits with status 1 on a problem. :func:`verify_source` is the same check as a function (the DMC-GB fetcher,
:mod:`torchrl_pqda.data.dmcgb`, uses it).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from torchrl_pqda.media.files import list_images, load_image
from torchrl_pqda.media.source import FrameSource

__all__ = ["Verification", "probe_video", "verify_source"]


@dataclasses.dataclass
class Verification:
    """What :func:`verify_source` found.

    Attributes:
        source: the source checked.
        checked: how many items were decoded (all, or a seeded sample).
        sizes: frame size ``(H, W)`` -> how many checked items have it.
        frames: frames per checked clip (``[]`` for images).
        problems: one line per problem (empty: the source passed).
    """

    source: FrameSource
    checked: int = 0
    sizes: Counter = dataclasses.field(default_factory=Counter)
    frames: list[int] = dataclasses.field(default_factory=list)
    problems: list[str] = dataclasses.field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether no problem was found."""
        return not self.problems

    def summary(self) -> str:
        """One line: items, how many checked, frame sizes, frames per clip, problems."""
        sizes = ", ".join(f"{h}x{w} ({n})" for (h, w), n in self.sizes.most_common(4))
        more = f" and {len(self.sizes) - 4} more sizes" if len(self.sizes) > 4 else ""
        frames = f"; {min(self.frames)}-{max(self.frames)} frames per clip" if self.frames else ""
        status = "ok" if self.ok else f"{len(self.problems)} problem(s)"
        return (f"{self.source.root}: {len(self.source)} {self.source.what}, {self.checked} decoded, frame size "
                f"{sizes or '-'}{more}{frames}: {status}")


def probe_video(path: str | Path) -> tuple[int, tuple[int, int]]:
    """Reads every frame of a video without keeping them: ``(frames, (H, W))``.

    Raises:
        ValueError: the file does not open or yields no frame (the message names it).

    Examples:
        >>> import tempfile, os, cv2, numpy as np
        >>> p = os.path.join(tempfile.mkdtemp(), "video0.mp4")
        >>> w = cv2.VideoWriter(p, cv2.VideoWriter_fourcc(*"mp4v"), 25, (32, 24))
        >>> for i in range(4):
        ...     _ = w.write(np.full((24, 32, 3), 60 * i, np.uint8))
        >>> w.release()
        >>> probe_video(p)
        (4, (24, 32))
    """
    import cv2

    cap = cv2.VideoCapture(str(path))
    count, shape = 0, None
    try:
        if not cap.isOpened():
            raise ValueError(f"cannot open video {str(path)!r}")
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            count, shape = count + 1, shape or frame.shape[:2]
    finally:
        cap.release()
    if not count:
        raise ValueError(f"video {str(path)!r} decoded to 0 frames")
    return count, tuple(shape)


def _probe(source: FrameSource, index: int) -> tuple[int, tuple[int, int]]:
    item = source.items[index]
    if source.kind == "videos":
        return probe_video(item)
    if source.kind == "frames":
        files = list_images(item)
        shapes = {load_image(f).shape[:2] for f in files}  # every frame decodes
        if len(shapes) != 1:
            raise ValueError(f"frame folder {str(item)!r} mixes frame sizes {sorted(shapes)}")
        return len(files), shapes.pop()
    return 1, load_image(item).shape[:2]


def verify_source(
    source: FrameSource,
    *,
    count: int | None = None,
    min_size: int | None = None,
    sample: int | None = None,
    seed: int = 0,
) -> Verification:
    """Decodes the items of ``source`` (all, or a seeded sample) and checks their number and frame size.

    Args:
        source: what to check (:meth:`FrameSource.images`, :meth:`FrameSource.clips`, ...).
        count: the number of items expected (``None``: any).
        min_size: the smallest frame height and width accepted (DMC-GB asserts 100 for its clips).
        sample: decode this many items, drawn with ``seed`` (``None``: all).
        seed: seed of the sample.

    Examples:
        >>> from torchrl_pqda.media import SKIMAGE_TEST_PHOTOS
        >>> report = verify_source(FrameSource.skimage_photos(SKIMAGE_TEST_PHOTOS), count=5, min_size=100)
        >>> report.ok, report.checked
        (True, 5)
        >>> verify_source(FrameSource.skimage_photos(SKIMAGE_TEST_PHOTOS), count=6).problems
        ['found 5 scikit-image photographs, expected 6']
    """
    report = Verification(source)
    if count is not None and len(source) != count:
        report.problems.append(f"found {len(source)} {source.what}, expected {count}")
    indices = range(len(source))
    if sample is not None and sample < len(source):
        indices = sorted(np.random.default_rng(seed).choice(len(source), size=sample, replace=False))
    for i in indices:
        try:
            frames, (h, w) = _probe(source, int(i))
        except Exception as err:  # noqa: BLE001 - any decoder failure is a problem to report, not a crash
            report.problems.append(f"{source.items[i]}: {err}")
            continue
        report.checked += 1
        report.sizes[(h, w)] += 1
        if not source.is_still:
            report.frames.append(frames)
        if min_size is not None and min(h, w) < min_size:
            report.problems.append(f"{source.items[i]}: frames {h}x{w}, smaller than {min_size} pixels")
    return report


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", choices=["images", "clips"], help="images (any tree) or clips (videos / frame folders)")
    p.add_argument("path", help="the folder")
    p.add_argument("--count", type=int, default=None, help="number of items expected")
    p.add_argument("--min-size", type=int, default=None, help="smallest frame height and width accepted")
    p.add_argument("--sample", type=int, default=None, help="decode this many items (seeded), not all")
    args = p.parse_args(argv)
    try:
        source = FrameSource.images(args.path) if args.kind == "images" else FrameSource.clips(args.path)
    except (FileNotFoundError, ValueError) as err:
        print(err, file=sys.stderr)
        return 1
    report = verify_source(source, count=args.count, min_size=args.min_size, sample=args.sample)
    print(report.summary())
    for line in report.problems[:20]:
        print(f"  {line}")
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
