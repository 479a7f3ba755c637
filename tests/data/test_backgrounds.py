"""Behaviour tests of the background sources (image folders, video folders, the scikit-image default)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from torchrl_pqda.data.background_source import BackgroundSource
from torchrl_pqda.data.backgrounds import (
    ImageFolderBackground,
    SkimageBackground,
    VideoFolderBackground,
    make_background,
)
from torchrl_pqda.media import decode_video, list_images


def _write_images(root: Path, n: int, size=(40, 60)) -> list[Path]:
    paths = []
    for i in range(n):
        sub = root / "a" / f"class{i % 2}"  # Places365-like nested layout
        sub.mkdir(parents=True, exist_ok=True)
        p = sub / f"{i:08d}.jpg"
        img = np.zeros((*size, 3), np.uint8)
        img[..., 2] = 20 * i  # BGR on disk: red channel = 20 * i
        cv2.imwrite(str(p), img)
        paths.append(p)
    return paths


def _write_video(path: Path, frames: int = 12, size: int = 32) -> None:
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 25, (size, size))
    for t in range(frames):
        w.write(np.full((size, size, 3), 20 * t, np.uint8))
    w.release()


def test_image_folder_pool_and_sampling(tmp_path):
    _write_images(tmp_path, 4)
    src = ImageFolderBackground(tmp_path, pool_size=8, size=16, seed=0)
    assert src.pool.shape == (8, 3, 16, 16) and src.pool.dtype == torch.uint8 and src.num_files == 4
    reds = set(src.pool[:, 0].float().mean((1, 2)).round().tolist())
    assert len(reds) == 4  # every image is in the pool, RGB order (red = what was written as red)
    g = torch.Generator().manual_seed(0)
    out = src.sample(5, num_frames=3, size=16, generator=g)
    assert out.shape == (5, 3, 3, 16, 16) and out.dtype == torch.uint8
    assert torch.equal(out[:, 0], out[:, 2])  # still image across stacked frames
    g2 = torch.Generator().manual_seed(0)
    assert torch.equal(out, src.sample(5, 3, 16, generator=g2))  # same generator state, same draw
    assert src.sample(2, 3, size=(8, 12)).shape == (2, 3, 3, 8, 12)  # on-the-fly resize


def test_image_folder_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope"):
        ImageFolderBackground(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="empty"):
        ImageFolderBackground(tmp_path / "empty")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "x.jpg").write_bytes(b"not an image")
    with pytest.raises(ValueError, match="bad"):
        ImageFolderBackground(bad)
    # a few corrupt files among good ones: skipped with one warning that counts them
    mixed = tmp_path / "mixed"
    _write_images(mixed, 3)
    (mixed / "c1.png").write_bytes(b"junk")
    (mixed / "c2.jpg").write_bytes(b"junk")
    with pytest.warns(RuntimeWarning, match="skipped 2 of 5"):
        src = ImageFolderBackground(mixed, pool_size=4, size=8, max_files=10)
    assert src.num_files == 3


def test_video_folder_consecutive_frames(tmp_path):
    for i in range(2):
        _write_video(tmp_path / f"video{i}.mp4", frames=12)
    assert decode_video(tmp_path / "video0.mp4").shape == (12, 32, 32, 3)
    src = VideoFolderBackground(tmp_path, size=16)
    assert src.is_video and len(src) == 24 and src.clip_lengths.tolist() == [12, 12]
    idx = src.sample_indices(50, 3, torch.Generator().manual_seed(0))
    assert ((idx[:, 1:] - idx[:, :-1]) == 1).all()
    assert ((idx // 12) == (idx[:, :1] // 12)).all()  # never crosses into the next clip
    out = src.sample(4, 3, generator=torch.Generator().manual_seed(1))
    v = out[:, :, 0].float().mean((-2, -1))  # brightness grows by ~20 per frame in the clip
    assert ((v[:, 1:] - v[:, :-1]) > 10).all()


def test_video_errors(tmp_path):
    (tmp_path / "video0.mp4").write_bytes(b"not a video")
    with pytest.raises(ValueError, match="video0.mp4"):
        VideoFolderBackground(tmp_path)
    with pytest.raises(ValueError, match="video0.mp4"):
        decode_video(tmp_path / "video0.mp4")
    _write_video(tmp_path / "video1.mp4")
    with pytest.warns(RuntimeWarning, match="skipped 1 of 2"):
        src = VideoFolderBackground(tmp_path, size=8)
    assert src.num_files == 1


def test_make_background_detects_kind(tmp_path):
    imgs, vids = tmp_path / "imgs", tmp_path / "vids"
    _write_images(imgs, 2)
    vids.mkdir()
    _write_video(vids / "video0.mp4")
    assert isinstance(make_background(str(imgs), size=8, pool_size=4), ImageFolderBackground)
    assert isinstance(make_background(vids, size=8), VideoFolderBackground)
    assert isinstance(make_background(vids / "video0.mp4", size=8), VideoFolderBackground)
    src = BackgroundSource(torch.zeros(1, 3, 4, 4, dtype=torch.uint8))
    assert make_background(src) is src
    with pytest.raises(FileNotFoundError, match="skimagee"):
        make_background("skimagee")
    assert len(list_images(imgs)) == 2


def test_skimage_default_is_real_photographs():
    src = make_background("skimage", size=84, pool_size=32)
    assert isinstance(src, SkimageBackground) and src.pool.shape == (32, 3, 84, 84)
    assert src.num_files >= 10
    # natural photographs: varied content, not flat test patterns
    assert src.pool.float().std((1, 2, 3)).min() > 5


def test_dmcgb_clips_decode(dmcgb_root):
    src = VideoFolderBackground(dmcgb_root / "video_hard", size=84, max_frames=30, max_videos=2)
    assert src.clip_lengths.tolist() == [30, 30]
    assert src.sample(3, 3).shape == (3, 3, 3, 84, 84)


# ------------------------------------------------------------------------------------------- background motion
def _stripes(n: int = 6, size: int = 32) -> BackgroundSource:
    """Pool entry i: a horizontal ramp (column x has value 4x) plus 40 * i in the green channel, so a window's
    position and the image it came from can both be read off the pixels."""
    ramp = (torch.arange(size) * 4).view(1, 1, size).expand(3, size, size).clone()
    pool = torch.stack([ramp for _ in range(n)]).to(torch.uint8)
    pool[:, 1] = (40 * torch.arange(n)).view(n, 1, 1).to(torch.uint8)
    return BackgroundSource(pool)


def test_static_motion_repeats_one_image_and_per_frame_draws_one_per_frame():
    src = _stripes()
    still = src.sample(64, 3, generator=torch.Generator().manual_seed(0), motion="static")
    assert (still == still[:, :1]).all()
    moving = src.sample(64, 3, generator=torch.Generator().manual_seed(0), motion="per_frame")
    ids = moving[:, :, 1, 0, 0] // 40  # the pool entry of each frame
    assert (moving == src.pool[ids.long()]).all()  # each frame a whole pool image
    assert (ids[:, 1:] != ids[:, :-1]).any(1).float().mean() > 0.8  # independent draws: most samples change
    assert torch.equal(moving, src.sample(64, 3, generator=torch.Generator().manual_seed(0), motion="per_frame"))


def test_pan_moves_one_image_smoothly_inside_its_borders():
    src = _stripes()
    out = src.sample(64, 3, generator=torch.Generator().manual_seed(1), motion="pan")
    assert (out[:, :, 1] == out[:, :1, 1]).all()  # one image (its green level) for the whole stack
    left = out[:, :, 0, :, 0].float().mean(-1)  # the window's left edge, read off the ramp
    step = (left[:, 1:] - left[:, :-1]).abs()
    assert step.max() <= 4 * 32 * 0.12 and (step > 0).float().mean() > 0.5  # moves, a few pixels a frame
    assert out[:, :, 0].max() <= 124  # never beyond the image's right border (ramp max 4 * 31)
    draw = src.draw(64, 3, torch.Generator().manual_seed(1), motion="pan")
    assert draw.window.shape == (64, 3, 3) and ((draw.window[..., 0] > 0) & (draw.window[..., 0] <= 1)).all()
    assert (draw.window[..., 1:].abs() <= 1 - draw.window[..., :1] + 1e-6).all()  # the window stays inside


def test_video_motion_needs_clips_and_none_is_the_sources_own():
    with pytest.raises(ValueError, match="needs a video source"):
        _stripes().draw(2, 3, motion="video")
    with pytest.raises(ValueError, match="'walk'"):
        _stripes().draw(2, 3, motion="walk")
    pool = torch.arange(30, dtype=torch.uint8).view(30, 1, 1, 1).expand(30, 3, 4, 4).contiguous()
    clips = BackgroundSource(pool, clip_lengths=[15, 15])
    idx = clips.draw(20, 3, torch.Generator().manual_seed(0)).idx  # None: consecutive clip frames
    assert ((idx[:, 1:] - idx[:, :-1]) == 1).all()
    still = clips.draw(20, 3, torch.Generator().manual_seed(0), motion="static").idx
    assert (still == still[:, :1]).all()  # a clip's frames as stills
