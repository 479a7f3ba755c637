"""The frames-once replay buffer returns the stacks the env produced, survives a dump, and is small."""

import functools

import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs import ParallelEnv
from torchrl.modules import RandomPolicy

from torchrl_pqda.data import make_replay_buffer
from torchrl_pqda.envs import make_env
from torchrl_pqda.transforms.gmm_mask import GMMMaskTransform

KEYS = ("pixels", "mask")
CHECKED = ("pixels", "mask", ("next", "pixels"), ("next", "mask"), "action", ("next", "reward"))


def synthetic_steps(episode_lengths: list[list[int]], k: int = 3, size: int = 2) -> TensorDict:
    """``[workers, T]`` steps whose frame value encodes (worker, step), stacked with CatFrames' same padding.

    Worker ``w`` plays episodes of the given lengths back to back; frame ``j`` of its stream is constant
    ``(w * 100 + j) % 256``, its mask ``j % 2``.
    """
    def frames(value, first, i, channels):  # the same-padded stack ending at frame i of an episode from `first`
        return torch.cat([torch.full((channels, size, size), value(max(i - d, first)), dtype=torch.uint8)
                          for d in range(k - 1, -1, -1)])

    workers = []
    for w, lengths in enumerate(episode_lengths):
        pixels, mask, nxt_pixels, nxt_mask, done, count = [], [], [], [], [], []
        rgb, binary = (lambda i, w=w: (w * 100 + i) % 256), (lambda i: i % 2)
        j = 0  # frame counter of this worker: an episode of T steps has T + 1 frames
        for length in lengths:
            first = j
            for t in range(length):
                pixels.append(frames(rgb, first, j, 3))
                mask.append(frames(binary, first, j, 1))
                nxt_pixels.append(frames(rgb, first, j + 1, 3))
                nxt_mask.append(frames(binary, first, j + 1, 1))
                done.append(t == length - 1)
                count.append(t)
                j += 1
            j += 1
        n = len(done)
        workers.append(TensorDict(
            pixels=torch.stack(pixels), mask=torch.stack(mask), step_count=torch.tensor(count).view(n, 1),
            action=torch.arange(n, dtype=torch.float32).view(n, 1) + 1000 * w,
            next=TensorDict(pixels=torch.stack(nxt_pixels), mask=torch.stack(nxt_mask),
                            reward=torch.rand(n, 1), done=torch.tensor(done).view(n, 1),
                            terminated=torch.zeros(n, 1, dtype=torch.bool)),
            batch_size=[n],
        ))
    return torch.stack(workers)


def assert_stored_as_given(rb, steps, index):
    """Every transition read back at its slot has the stacks and entries it was extended with."""
    got = rb.storage.get(index.reshape(-1))
    want = steps.reshape(-1)
    for key in CHECKED:
        assert torch.equal(got[key], want[key]), key


@pytest.mark.slow
def test_stacks_from_a_parallel_env_collector_equal_the_env_stacks():
    """2 workers with different episode lengths (10 and 8 steps), GMM masks, episodes across collector batches."""
    make = functools.partial(make_env, "cartpole-swingup", render_quality="fast", image_size=32,
                             mask=functools.partial(GMMMaskTransform, warmup_frames=2))
    env = ParallelEnv(2, make, create_env_kwargs=[{"seed": 0, "action_repeat": 100},
                                                  {"seed": 1, "action_repeat": 125}])
    collector = Collector(env, RandomPolicy(env.action_spec), frames_per_batch=6, total_frames=48)
    rb = make_replay_buffer(200, batch_size=64, frame_keys=KEYS, frame_stack=3)
    batches = []
    for batch in collector:
        batch = batch.select(*CHECKED, ("next", "done"), ("next", "terminated"), "step_count")
        batches.append((batch, rb.extend(batch)))
    collector.shutdown()
    steps = torch.cat([b for b, _ in batches], 1)
    index = torch.cat([i for _, i in batches], 1)
    assert steps.shape == (2, 24)
    counts = steps["step_count"].squeeze(-1)
    assert (counts == 0).sum() >= 5 and counts.max() >= 7  # first steps of several episodes, and mid-episode
    assert not torch.equal(counts[0], counts[1])  # the workers' episodes do not start together
    assert steps["mask"].float().mean() not in (0.0, 1.0)
    assert_stored_as_given(rb, steps, index)

    batch = rb.sample()  # sampled transitions are stored ones, with their env stacks
    where = {int(s): i for i, s in enumerate(index.reshape(-1))}
    want = steps.reshape(-1)[torch.tensor([where[int(s)] for s in batch["index"]])]
    for key in CHECKED:
        assert torch.equal(batch[key], want[key]), key


def test_single_env_rollout_pads_each_episode_start():
    env = make_env("cartpole-swingup", seed=0, render_quality="fast", image_size=32, action_repeat=125,
                   mask=GMMMaskTransform)
    steps = env.rollout(20, break_when_any_done=False)  # episodes of 8 steps: starts at 0, 8, 16
    env.close()
    rb = make_replay_buffer(100, batch_size=8, frame_keys=KEYS, frame_stack=3)
    index = rb.extend(steps.select(*CHECKED, ("next", "done"), ("next", "terminated"), "step_count"))
    assert index.shape == (20,)
    assert_stored_as_given(rb, steps, index)
    first = rb.storage.get(index[8:9])["pixels"][0]
    assert torch.equal(first[:3], first[6:]) and torch.equal(first[3:6], first[6:])  # [f0, f0, f0]


def test_synthetic_workers_wrapping_storage_and_partial_batches():
    steps = synthetic_steps([[5, 7, 4], [3, 9, 4]])  # [2, 16], episodes end at different steps
    rb = make_replay_buffer(40, batch_size=256, frame_keys=KEYS, frame_stack=3)
    index = torch.cat([rb.extend(steps[:, t:t + 3]) for t in range(0, 16, 3)], 1)  # episodes across extends
    assert_stored_as_given(rb, steps, index)
    more = synthetic_steps([[6, 6], [4, 8]])
    more["action"] += 500
    more_index = rb.extend(more)  # 2 x 12 steps + 4 first rows: overwrites the oldest rows
    assert_stored_as_given(rb, more, more_index)
    batch = rb.sample()
    assert torch.isin(batch["index"], more_index.reshape(-1)).float().mean() > 0.5
    # transitions whose first frames were overwritten are never sampled: every sample is a stored transition
    assert_are_transitions_of(batch, torch.cat([steps.reshape(-1), more.reshape(-1)]))


def assert_are_transitions_of(batch, steps):
    """Each transition of ``batch`` equals the step of ``steps`` with its (unique) action."""
    where = {float(a): i for i, a in enumerate(steps["action"].reshape(-1))}
    want = steps[torch.tensor([where[float(a)] for a in batch["action"].reshape(-1)])]
    for key in CHECKED:
        assert torch.equal(batch[key], want[key]), key


@pytest.mark.parametrize("capacity", [100, 60, 300])
def test_dumped_buffer_reloads_the_same_stacks(tmp_path, capacity):
    steps = synthetic_steps([[10, 12, 9], [14, 8, 9]])  # 62 transitions, 6 episodes: 68 rows
    rb = make_replay_buffer(100, batch_size=32, frame_keys=KEYS, frame_stack=3)
    rb.extend(steps)
    rb.dumps(tmp_path / "buffer")
    loaded = make_replay_buffer(capacity, batch_size=32, frame_keys=KEYS, frame_stack=3)
    loaded.loads(tmp_path / "buffer")
    if capacity == 100:  # same capacity: the same draws give the same batches
        torch.manual_seed(3)
        before = rb.sample()
        torch.manual_seed(3)
        after = loaded.sample()
        for key in CHECKED:
            assert torch.equal(before[key], after[key]), key
    kept = loaded.storage.sampleable(torch.arange(len(loaded)))
    assert (kept.sum() == 62) if capacity >= 68 else (0 < kept.sum() < 62)  # 60 rows: the oldest are gone
    assert_are_transitions_of(loaded.storage.get(torch.arange(len(loaded))[kept]), steps.reshape(-1))
    # a loaded buffer's envs start new episodes, written after the loaded rows
    new = synthetic_steps([[4], [4]])
    new["action"] += 500
    assert_stored_as_given(loaded, new, loaded.extend(new))


def test_bytes_per_transition_with_masks_at_84x84(tmp_path):
    """Measured from the dumped files: one 84x84 frame (21168 B) and mask (7056 B) per step, + 1/T rows."""
    steps = synthetic_steps([[20] * 3, [20] * 3], size=84)  # 120 transitions, 6 episodes: 126 rows
    rb = make_replay_buffer(126, frame_keys=KEYS, frame_stack=3)
    rb.extend(steps.select(*CHECKED, ("next", "done"), ("next", "terminated")))
    rb.dumps(tmp_path / "buffer")
    size = sum(f.stat().st_size for f in (tmp_path / "buffer").rglob("*") if f.is_file())
    per_transition = size / 120
    assert 28224 * 126 / 120 <= per_transition <= 34_000, per_transition


def test_bad_input_is_refused():
    rb = make_replay_buffer(100, frame_keys=KEYS, frame_stack=3)
    steps = synthetic_steps([[4], [4]])
    with pytest.raises(KeyError, match="mask"):
        rb.extend(steps.exclude("mask"))
    with pytest.raises(ValueError, match="multiple of frame_stack"):
        make_replay_buffer(100, frame_keys=KEYS, frame_stack=2).extend(steps)
    rb.extend(steps[:, :2])
    with pytest.raises(ValueError, match="step_count says a new episode"):
        rb.extend(steps[:, :2])  # the same first steps again: a gap in the workers' streams
    with pytest.raises(ValueError, match="extend of 12 rows"):
        make_replay_buffer(10, frame_keys=KEYS).extend(synthetic_steps([[5], [5]]))
