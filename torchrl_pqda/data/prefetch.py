"""Batches sampled ahead in a background thread, each batch's randomness fixed by its number.

TorchRL's ``ReplayBuffer(prefetch=n)`` samples in ``n`` threads that draw the indices and the augmentations when
they run, so a batch depends on thread timing: how many rows an ``extend`` had written before the thread ran,
which thread drew first from a transform's generator, and the global torch generator the policy shares. Two runs
of one seed differed that way. Here:

- batch ``i``'s indices are drawn in the caller's thread when it is queued, from the rows stored then, with a
  generator seeded from ``(seed, i)``;
- one worker thread gathers and transforms the queued batches in order, and before batch ``i`` reseeds every
  sampling-time transform's generator from ``(that transform's seed, i)``;
- :meth:`SeededPrefetcher.extend` waits for the queued batches first, so no write overlaps a gather.

So batch ``i`` is a function of the seed, ``i`` and the rows stored when it was queued, whatever the timing.
The state (:meth:`SeededPrefetcher.state_dict`) is the next batch's number and the queued batches' indices;
a loaded state continues the same stream, which is what a resumed run needs.
"""

from __future__ import annotations

import collections
from concurrent.futures import Future, ThreadPoolExecutor, wait

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs import Compose

__all__ = ["SeededPrefetcher", "batch_seed", "sampling_generators"]


def sampling_generators(replay_buffer) -> list[torch.Generator]:
    """The own generators of a buffer's sampling-time transforms (augmentation RNG), in transform order: every
    transform with a ``torch.Generator`` as its ``generator`` (``SamplingTransform``'s; read by that attribute, so
    the data layer imports nothing from the transforms above it)."""

    def walk(transform) -> list:
        if isinstance(transform, Compose):
            return [t for inner in transform.transforms for t in walk(inner)]
        return [transform]

    transform = None if replay_buffer is None else replay_buffer.transform
    return [t.generator for t in walk(transform) if isinstance(getattr(t, "generator", None), torch.Generator)]


def batch_seed(seed: int, batch: int) -> int:
    """A seed for batch number ``batch`` of a stream seeded ``seed`` (numpy's ``SeedSequence`` mixing).

    Examples:
        >>> batch_seed(0, 1) == batch_seed(0, 1) != batch_seed(0, 2)
        True
    """
    state = np.random.SeedSequence([int(seed) % 2**64, int(batch)]).generate_state(1, np.uint64)
    return int(state[0]) & (2**63 - 1)


class SeededPrefetcher:
    """Samples a replay buffer's batches ahead, in one background thread, reproducibly (see the module docstring).

    Extend and sample through it, not through the buffer (an ``extend`` must wait for the queued gathers).

    Args:
        replay_buffer: a TorchRL replay buffer built without ``prefetch`` (this class does the prefetching),
            with a ``batch_size``.
        depth: batches queued ahead (``0``: each batch is sampled when asked for, in the caller's thread).
        seed: seed of the batches' indices.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
        >>> def stream(depth):
        ...     rb = TensorDictReplayBuffer(storage=LazyTensorStorage(100), batch_size=4)
        ...     batches = SeededPrefetcher(rb, depth=depth, seed=0)
        ...     batches.extend(TensorDict(x=torch.arange(10), batch_size=[10]))
        ...     return [batches.sample()["x"].tolist() for _ in range(3)]
        >>> stream(2) == stream(2) == stream(0)
        True
    """

    def __init__(self, replay_buffer, depth: int = 2, seed: int = 0) -> None:
        if not isinstance(depth, int) or depth < 0:
            raise ValueError(f"depth must be an int >= 0 (batches queued ahead), got {depth!r}.")
        if replay_buffer.batch_size is None:
            raise ValueError("SeededPrefetcher needs a replay buffer built with a batch_size.")
        self.buffer = replay_buffer
        self.depth = depth
        self.seed = int(seed)
        self._generators = sampling_generators(replay_buffer)
        self._base_seeds = [g.initial_seed() for g in self._generators]
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="prefetch") if depth else None
        self._queue: collections.deque[tuple[int, torch.Tensor, Future | None]] = collections.deque()
        self._next = 0  # the number of the next batch to queue

    def __len__(self) -> int:
        return len(self.buffer)

    # ------------------------------------------------------------------------------------------------ stream
    def extend(self, data: TensorDictBase):
        """``replay_buffer.extend(data)`` once every queued batch is gathered (so none reads a row being written)."""
        self.wait()
        return self.buffer.extend(data)

    def sample(self) -> TensorDictBase:
        """The next batch of the stream (then the queue is topped up to ``depth``)."""
        if not self._queue:
            self._queue_batch()
        number, index, future = self._queue.popleft()
        batch = future.result() if future is not None else self._gather(number, index)
        while len(self._queue) < self.depth:
            self._queue_batch()
        return batch

    def wait(self) -> None:
        """Block until every queued batch is gathered (their errors are raised by :meth:`sample`)."""
        wait([future for _, _, future in self._queue if future is not None])

    def close(self) -> None:
        """Drop the queue and stop the worker thread."""
        self.wait()
        self._queue.clear()
        if self._executor is not None:
            self._executor.shutdown(wait=True)

    def _queue_batch(self, index: torch.Tensor | None = None) -> None:
        number = self._next
        self._next += 1
        if index is None:
            self.buffer.set_rng(torch.Generator().manual_seed(batch_seed(self.seed, number)))
            index, _info = self.buffer.sampler.sample(self.buffer.storage, self.buffer.batch_size)
        future = None if self._executor is None else self._executor.submit(self._gather, number, index)
        self._queue.append((number, index, future))

    def _gather(self, number: int, index: torch.Tensor) -> TensorDictBase:
        for generator, base in zip(self._generators, self._base_seeds):
            generator.manual_seed(batch_seed(base, number))
        data = self.buffer.storage.get(index)
        transform = self.buffer.transform
        if transform is not None and len(transform):
            with data.unlock_():
                data = transform(data)
        return data

    # ------------------------------------------------------------------------------------------------- state
    def state_dict(self) -> dict:
        """The next batch's number and the queued batches' indices (what :meth:`load_state_dict` continues from)."""
        return {"next": self._next - len(self._queue), "queued": [index.clone() for _, index, _ in self._queue]}

    def load_state_dict(self, state: dict) -> None:
        """Continue the stream :meth:`state_dict` described: the queued batches are queued again, same indices.

        Load the buffer's rows first: the queued batches are gathered from it.
        """
        self.wait()
        self._queue.clear()
        self._next = int(state["next"])
        for index in state["queued"]:
            self._queue_batch(index)
