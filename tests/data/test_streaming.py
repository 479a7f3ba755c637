"""The streamed image folder: fresh images every batch from the whole folder, seeded, bounded, picked for a large
folder."""

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from torchrl_pqda.data.backgrounds import background_frames, make_background
from torchrl_pqda.data.streaming import StreamingImageBackground, random_resized_crop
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
