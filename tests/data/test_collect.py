"""Collection in one process or in `collect.workers` processes stores the same kind of buffer content."""

from pathlib import Path

import pytest
import torch
from torchrl.collectors import MultiSyncCollector
from torchrl.modules import RandomPolicy

from torchrl_pqda.data.replay import select_stored
from torchrl_pqda.keys import MASK, PIXELS, TRAJ_ID
from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.factories import make_buffer, make_collector, make_train_env

ROOT = Path(__file__).resolve().parents[2]


def config(*overrides):
    return compose("budget=smoke", "buffer.prefetch=0", "augment.pool_size=8", *overrides)


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_workers_store_separate_trajectories_with_their_masks(workers, tmp_path):
    # pqda: GMM masks computed at collection, inside each worker's env; action repeat 100: 10-step episodes,
    # so trajectories end and start again within the run
    cfg = config("algo=pqda", f"collect.workers={workers}", "collect.frames_per_batch=4", "env.image_size=32",
                 "env.action_repeat=100", "collect.frames=4800")  # the buffer holds the 48 steps
    env = make_train_env(cfg)
    buffer = make_buffer(cfg, scratch_dir=str(tmp_path))
    collector = make_collector(cfg, RandomPolicy(env.action_spec), total_frames=24 * workers, env=env)
    assert isinstance(collector, MultiSyncCollector) == (workers > 1)
    batches, slots = [], []
    for batch in collector:
        assert batch.shape == ((workers, 4) if workers > 1 else (4,))  # [workers, T]: each worker's steps in order
        stored = select_stored(batch)
        batches.append(stored.reshape(-1))
        slots.append(buffer.extend(stored).reshape(-1))
    collector.shutdown()
    steps, slots = torch.cat(batches), torch.cat(slots)
    assert len(steps) == 24 * workers

    # read back at their slots, the stored steps are the collected ones: the buffer keeps one frame per step
    # and rebuilds each stack from that step's own worker and episode, so any mix-up of trajectories shows here
    rows = buffer.storage.get(slots)
    for key in (PIXELS, MASK, ("next", PIXELS), ("next", MASK), "action", ("next", "reward"), TRAJ_ID):
        assert torch.equal(rows[key], steps[key]), key
    assert rows[MASK].dtype == torch.uint8 and rows[MASK].shape[1:] == (3, 32, 32)
    assert 0.0 < rows["next", MASK][:, -1].float().mean() < 1.0  # past the warm-up: real foreground masks

    ids = rows[TRAJ_ID]
    assert len(ids.unique()) == 3 * workers  # 24 steps of 10-step episodes per worker: 3 trajectories each
    for traj in ids.unique():  # within a trajectory, each step starts where the previous one ended
        own = rows[ids == traj]
        assert torch.equal(own[PIXELS][1:], own["next", PIXELS][:-1])
        assert torch.equal(own[MASK][1:], own["next", MASK][:-1])
        assert not own["next", "done"][:-1].any()
    if workers > 1:  # the workers' envs are seeded apart: their first frames differ
        first = [rows[ids == t][PIXELS][0] for t in ids.unique()[:2]]
        assert not torch.equal(*first)

    sample = buffer.sample()  # sampled transitions are stored ones (pixels come back shifted and augmented)
    stored_rows = buffer.storage.get(sample["index"])
    for key in ("action", ("next", "reward"), TRAJ_ID):
        assert torch.equal(sample[key], stored_rows[key]), key
    assert set(sample[TRAJ_ID].tolist()) <= set(ids.tolist())


def test_frames_per_batch_and_workers_are_checked():
    with pytest.raises(ValueError, match=r"collect.workers and collect.frames_per_batch must be >= 1, got 0"):
        make_collector(config("collect.workers=0"), None, total_frames=8)


def _shift(x: torch.Tensor, dy: int, dx: int, pad: int = 4) -> torch.Tensor:
    """DrQ's shift written out: replicate-pad by ``pad``, crop at ``(dy, dx)`` (``(pad, pad)``: identity)."""
    h, w = x.shape[-2:]
    padded = torch.nn.functional.pad(x[None].float(), [pad] * 4, mode="replicate")[0]
    return padded[..., dy:dy + h, dx:dx + w].to(x.dtype)


def test_a_sampled_batch_has_each_mask_channel_shifted_with_its_own_frame(tmp_path):
    """Through the recipe's own buffer and transforms (pqda: shift, then FBDA), every sampled mask channel is its
    stored mask shifted by the offset that took its stored frame to the sampled one. Fails when the shift moves
    the frames but not the mask (made as a bug in a copy: ``RandomShift([PIXELS])`` in
    ``make_sampling_transforms``; this test failed with a mask left unshifted)."""
    cfg = config("algo=pqda", "env.image_size=32", "env.action_repeat=100", "collect.frames=4800",
                 "buffer.batch_size=32")
    env = make_train_env(cfg)
    buffer = make_buffer(cfg, scratch_dir=str(tmp_path))
    for batch in make_collector(cfg, RandomPolicy(env.action_spec), total_frames=30, env=env):
        buffer.extend(select_stored(batch))
    sampled, info = buffer.sample(return_info=True)
    stored = buffer.storage.get(info["index"])
    assert "pixels_aug" in sampled  # FBDA ran after the shift
    moved = 0
    for i in range(32):
        offsets = [(dy, dx) for dy in range(9) for dx in range(9)
                   if torch.equal(_shift(stored[PIXELS][i], dy, dx), sampled[PIXELS][i])]
        assert offsets, f"sample {i}: the sampled frames are no shift of the stored ones"
        assert any(torch.equal(_shift(stored[MASK][i], dy, dx), sampled[MASK][i]) for dy, dx in offsets), i
        moved += offsets != [(4, 4)]
    assert moved > 16  # the shift is not the identity for most samples
    assert stored[MASK].float().mean() > 0  # real masks, so an unshifted one differs
