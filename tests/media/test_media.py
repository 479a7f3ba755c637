"""The media layer: one frame source over images, videos and frame folders, shared by env looks and pools."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from torchrl_pqda.data.backgrounds import ImageFolderBackground, SkimageBackground, VideoFolderBackground
from torchrl_pqda.media import SKIMAGE_PHOTOS, SKIMAGE_TRAIN_PHOTOS, FrameSource, VideoClips


def _write_video(path: Path, frames: int = 6, size: int = 24) -> None:
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 25, (size, size))
    for t in range(frames):
        w.write(np.full((size, size, 3), 30 * t + 10, np.uint8))
    w.release()


def _write_frames(folder: Path, n: int = 3) -> None:
    folder.mkdir(parents=True)
    for i in range(n):
        cv2.imwrite(str(folder / f"{i:05d}.png"), np.full((20, 30, 3), 60 * i, np.uint8))


def test_kinds_decode_to_one_shape(tmp_path):
    (tmp_path / "vids").mkdir()
    _write_video(tmp_path / "vids" / "video0.mp4")
    _write_frames(tmp_path / "davis" / "bear")
    videos = FrameSource.videos(tmp_path / "vids")
    frames = FrameSource.frame_folders(tmp_path / "davis")
    images = FrameSource.images(tmp_path / "davis")
    assert (videos.kind, frames.kind, images.kind) == ("videos", "frames", "images")
    assert videos.decode(0, size=(8, 12)).shape == (6, 8, 12, 3)
    assert frames.decode(0, size=(8, 12), max_frames=2).shape == (2, 8, 12, 3)
    assert images.decode(2).shape == (1, 20, 30, 3) and images.decode(2, size=8).shape == (1, 8, 8, 3)
    assert len(images) == 3 and images.subset([2, 0]).items == (images.items[2], images.items[0])
    # a video folder's clips: its videos if any, else its frame folders
    assert FrameSource.clips(tmp_path / "vids") == videos and FrameSource.clips(tmp_path / "davis") == frames


def test_decode_all_skips_and_warns_once_for_every_kind(tmp_path):
    (tmp_path / "v").mkdir()
    _write_video(tmp_path / "v" / "video0.mp4")
    (tmp_path / "v" / "video1.mp4").write_bytes(b"junk")
    (tmp_path / "v" / "video2.mp4").write_bytes(b"junk")
    with pytest.warns(RuntimeWarning, match="skipped 2 of 3 unreadable videos"):
        decoded = FrameSource.videos(tmp_path / "v").decode_all(size=8)
    assert [p.name for p, _ in decoded] == ["video0.mp4"]
    with pytest.raises(ValueError, match="none of the 2 videos .* could be decoded"):
        FrameSource.videos(tmp_path / "v").subset([1, 2]).decode_all()


def test_pools_and_clips_wrap_the_same_source(tmp_path):
    (tmp_path / "v").mkdir()
    for i in range(2):
        _write_video(tmp_path / "v" / f"video{i}.mp4")
    source = FrameSource.videos(tmp_path / "v")
    pool = VideoFolderBackground(source, size=8)
    clips = VideoClips(source)
    assert pool.frames == clips.source == source  # both know which files they show
    np.testing.assert_array_equal(pool.pool[6:12].permute(0, 2, 3, 1).numpy(),
                                  np.stack([clips.frame(1, t, (8, 8)) for t in range(6)]))


def test_skimage_source_knows_its_files_and_subsets_them():
    photos = FrameSource.skimage_photos()
    assert [p.name for p in photos.items] == list(SKIMAGE_PHOTOS)
    held_out = FrameSource.skimage_photos(SKIMAGE_PHOTOS[:4])
    assert set(held_out.items) <= set(photos.items) and len(held_out) == 4
    pool = SkimageBackground(pool_size=16, size=16)
    train = FrameSource.skimage_photos(SKIMAGE_TRAIN_PHOTOS)
    assert pool.frames == train and pool.num_files == len(SKIMAGE_TRAIN_PHOTOS) == len(train)
    sub = ImageFolderBackground(held_out, pool_size=8, size=16)
    assert sub.num_files == 4 and sub.root == photos.root
    with pytest.raises(ValueError, match="still images"):
        ImageFolderBackground(FrameSource("videos", photos.items, photos.root))


def test_still_source_clips_are_moving_crops():
    clips = VideoClips(FrameSource.skimage_photos(["astronaut.png"]))
    state = clips.start(0, np.random.RandomState(0))
    a, b = clips.frame(0, 0, (16, 16), state), clips.frame(0, 50, (16, 16), state)
    assert a.shape == (16, 16, 3) and not np.array_equal(a, b)  # the crop drifts over the photograph
    np.testing.assert_array_equal(a, clips.frame(0, 0, (16, 16), state))
