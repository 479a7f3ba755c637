"""SeededPrefetcher (data/prefetch.py): batches sampled ahead in a thread are the batches of the seed, whatever
the thread's timing."""

import time

import torch
from tensordict import TensorDict

from torchrl_pqda import RandomShift
from torchrl_pqda.data import SeededPrefetcher, make_replay_buffer


def stack(i):
    """The stacked pixels of agent step ``i`` of one episode: frames i-2, i-1, i (same-padded), frame j all j."""
    return torch.cat([torch.full((3, 8, 8), max(j, 0), dtype=torch.uint8) for j in (i - 2, i - 1, i)])


def episode_steps(start, n):
    """Steps ``start`` .. ``start + n - 1`` of one episode."""
    return TensorDict(pixels=torch.stack([stack(i) for i in range(start, start + n)]),
                      next=TensorDict(pixels=torch.stack([stack(i + 1) for i in range(start, start + n)]),
                                      done=torch.zeros(n, 1, dtype=torch.bool)), batch_size=[n])


def run_stream(slow_worker: bool, depth=2, seed=0, steps=6):
    """Interleave extends and samples as the recipe does; ``slow_worker`` delays every gather."""
    buffer = make_replay_buffer(64, 4, transforms=[RandomShift(seed=11)])
    stream = SeededPrefetcher(buffer, depth=depth, seed=seed)
    if slow_worker:
        get = buffer.storage.get
        buffer.storage.get = lambda index: (time.sleep(0.02), get(index))[1]
    stream.extend(episode_steps(0, 4))
    out = []
    for step in range(steps):
        out.append(stream.sample()["pixels"].clone())
        torch.rand(3)  # the policy draws from the global generator meanwhile
        stream.extend(episode_steps(4 + step, 1))  # the same episode goes on
    stream.close()
    return out


def test_prefetched_batches_do_not_depend_on_thread_timing():
    fast, slow = run_stream(False), run_stream(True)
    assert all(torch.equal(a, b) for a, b in zip(fast, slow))
    assert not all(torch.equal(a, b) for a, b in zip(fast, run_stream(False, seed=1)))  # the seed matters
