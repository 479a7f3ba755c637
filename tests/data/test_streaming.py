"""The streamed image folder: fresh images every batch from the whole folder, seeded, bounded, picked for a large
folder; the streamed clip folder: a bounded cache of decoded clips that the stream refreshes, seeded, picked for a
folder of many clips."""

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from torchrl_pqda.data.backgrounds import (
    STREAM_CLIPS,
    VideoFolderBackground,
    background_frames,
    make_background,
)
from torchrl_pqda.data.streaming import (
    StreamingImageBackground,
    StreamingVideoBackground,
    random_resized_crop,
)
from torchrl_pqda.transforms import FBDATransform

FILES = 5000


@pytest.fixture(scope="module")
def places(tmp_path_factory) -> Path:
    """5000 small JPEGs in 10 category subfolders (Places365's layout), file i a solid colour of its own."""
    root = tmp_path_factory.mktemp("places") / "train"
    for i in range(FILES):
        folder = root / f"category{i % 10}"
        folder.mkdir(parents=True, exist_ok=True)
        bgr = np.empty((24, 32, 3), np.uint8)
        bgr[:] = (128, 10 + 3 * (i // 70), 10 + 3 * (i % 70))
        cv2.imwrite(str(folder / f"{i:05d}.jpg"), bgr)
    return root


def _colours(pool: torch.Tensor) -> set:
    return {tuple(int(v) // 3 for v in px) for px in pool[:, :2, 4, 4].tolist()}  # (R, G) of each image, binned


def test_every_batch_draws_fresh_files_of_the_whole_folder(places):
    src = StreamingImageBackground(places, size=16, batch=64, workers=0, seed=0)
    assert src.num_files == FILES and len(background_frames(src)) == FILES  # what the disjointness check reads
    first = src.take(src.draw(64, 3, torch.Generator().manual_seed(0)), 16)
    second = src.take(src.draw(64, 3, torch.Generator().manual_seed(0)), 16)
    assert first.shape == (64, 3, 3, 16, 16) and (first == first[:, :1]).all()  # static: one image a sample
    a, b = _colours(first[:, 0]), _colours(second[:, 0])
    assert len(a) > 55 and len(b) > 55  # nearly every sample its own file (5000 to draw from)
    assert len(a & b) < 10  # the next batch is other files, not the same pool again
    assert src.pool.shape[0] == 64  # memory: one batch at a time, never the folder


def test_same_seed_same_backgrounds_with_workers(places):
    def stream(workers, seed=3):
        src = StreamingImageBackground(places, size=16, batch=32, workers=workers, seed=seed)
        out = [src.take(src.draw(32, 3, torch.Generator().manual_seed(1), "per_frame"), 16) for _ in range(3)]
        src.close()
        return torch.stack(out)

    inline = stream(0)
    assert torch.equal(inline, stream(2))  # two worker processes: the same stream, in order
    assert not torch.equal(inline, stream(0, seed=4))
    assert (inline[0, :, 1] != inline[0, :, 0]).any()  # per_frame: 96 images for 32 samples of 3 frames


def test_a_large_folder_is_streamed_and_a_small_one_pooled(places, tmp_path):
    streamed = make_background(places, size=16, pool_size=32)
    assert isinstance(streamed, StreamingImageBackground) and streamed.workers == 2
    small = tmp_path / "small"
    small.mkdir()
    for i in range(3):
        cv2.imwrite(str(small / f"{i}.jpg"), np.full((20, 20, 3), 60 * i, np.uint8))
    assert not isinstance(make_background(small, size=16, pool_size=32), StreamingImageBackground)
    fbda = FBDATransform(background=streamed, seed=0)
    from tensordict import TensorDict

    td = TensorDict(pixels=torch.zeros(8, 9, 16, 16, dtype=torch.uint8),
                    mask=torch.zeros(8, 3, 16, 16, dtype=torch.uint8), batch_size=[8])
    assert fbda(td)["pixels_aug"].float().mean() > 0  # the background came from the stream
    with pytest.raises(ValueError, match="video"):
        fbda.background.draw(2, 3, motion="video")
    streamed.close()


def test_random_resized_crop_keeps_size_and_flips():
    img = np.zeros((40, 60, 3), np.uint8)
    img[:, :30] = 255  # left half white
    flips = [random_resized_crop(img, (8, 8), np.random.default_rng(i), scale=(1.0, 1.0), ratio=(1.5, 1.5))
             for i in range(20)]
    assert all(f.shape == (8, 8, 3) for f in flips)
    left_white = [f[:, 0].mean() > f[:, -1].mean() for f in flips]
    assert 0 < sum(left_white) < 20  # flipped about half the time


CLIPS, FRAMES = 20, 6


@pytest.fixture(scope="module")
def clips(tmp_path_factory) -> Path:
    """20 DAVIS-style frame folders of 6 frames: frame t of clip c is a solid colour with R = 10 c, G = 20 t."""
    root = tmp_path_factory.mktemp("davis") / "480p"
    for c in range(CLIPS):
        folder = root / f"clip{c:02d}"
        folder.mkdir(parents=True)
        for t in range(FRAMES):
            cv2.imwrite(str(folder / f"{t:05d}.png"), np.full((24, 32, 3), (0, 20 * t, 10 * c), np.uint8))
    return root


def _clip_frame(backgrounds: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(clip, frame) of each background frame ``[..., 3, H, W]``, read back from its colour."""
    px = backgrounds[..., :, 4, 4].long()
    return (px[..., 0] + 5) // 10, (px[..., 1] + 10) // 20


def test_a_clip_stream_keeps_a_bounded_cache_and_shows_every_clip(clips):
    src = StreamingVideoBackground(clips, size=16, cache_clips=4, refresh_every=1, workers=0, seed=0)
    assert src.num_files == CLIPS and len(background_frames(src)) == CLIPS  # what the disjointness check reads
    seen = set()
    for i in range(30):
        bg = src.take(src.draw(8, 3, torch.Generator().manual_seed(i), "video"), 16)
        assert bg.shape == (8, 3, 3, 16, 16) and src.pool.shape[0] == 4 * FRAMES  # four clips held, no more
        clip, frame = _clip_frame(bg)
        assert (clip == clip[:, :1]).all()  # one clip per sample ...
        assert (frame[:, 1:] - frame[:, :-1] == 1).all()  # ... its consecutive frames
        seen |= set(clip[:, 0].tolist())
    assert seen == set(range(CLIPS)) and src.clips_seen == 4 + 29  # one clip replaced per draw after the first


def test_same_seed_same_clip_stream_with_workers(clips):
    def stream(workers, seed=1):
        src = StreamingVideoBackground(clips, size=16, cache_clips=3, refresh_every=2, workers=workers, seed=seed)
        out = [src.take(src.draw(6, 3, torch.Generator().manual_seed(i), "video"), 16) for i in range(8)]
        src.close()
        return torch.stack(out)

    inline = stream(0)
    assert torch.equal(inline, stream(2)) and not torch.equal(inline, stream(0, seed=2))


def test_a_folder_of_many_clips_is_streamed_and_one_of_few_decoded_whole(clips, tmp_path):
    assert not isinstance(make_background(clips, size=16), StreamingVideoBackground)  # an image tree, as Places365
    streamed = make_background(clips, size=16, clips=True)  # read as clips (what motion="video" asks for)
    assert isinstance(streamed, StreamingVideoBackground) and streamed.pool.shape[0] == STREAM_CLIPS * FRAMES
    streamed.close()
    few = tmp_path / "few"
    for c in range(3):
        (few / f"clip{c}").mkdir(parents=True)
        cv2.imwrite(str(few / f"clip{c}" / "00000.png"), np.full((24, 32, 3), 40 * c, np.uint8))
    assert isinstance(make_background(few, size=16, clips=True), VideoFolderBackground)
    fbda = FBDATransform(background=str(clips), motion="video", seed=0)  # a training clip folder of frame folders
    from tensordict import TensorDict

    td = TensorDict(pixels=torch.zeros(4, 9, 16, 16, dtype=torch.uint8),
                    mask=torch.zeros(4, 3, 16, 16, dtype=torch.uint8), batch_size=[4])
    fbda(td)
    assert isinstance(fbda.background, StreamingVideoBackground)
    fbda.background.close()
    with pytest.raises(ValueError, match="cache_clips must be an int >= 1"):
        StreamingVideoBackground(clips, cache_clips=0)

