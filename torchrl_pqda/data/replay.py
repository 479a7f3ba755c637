"""The replay buffer: each uint8 frame (and mask) stored once on memmap files, stacks rebuilt and augmented at
sampling.

A stored row holds one frame per stacked key, plus the transition's action and outcome: at 84x84 an RGB frame
is 21168 bytes and a mask 7056, so a transition costs 28 kB with masks, where storing the current and next
stacks (frame stack 3) cost 169 kB (``results/bench/buffer_memory.md``). The layout and its components are in
:mod:`torchrl_pqda.data.frame_stack_buffer`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import TensorDictReplayBuffer
from torchrl.envs import Compose, Transform

from torchrl_pqda.data.frame_stack_buffer import FrameStackSampler, FrameStackStorage, FrameStackWriter
from torchrl_pqda.keys import PIXELS, STORED_KEYS

__all__ = ["STORED_KEYS", "make_replay_buffer", "select_stored"]


def make_replay_buffer(
    capacity: int,
    batch_size: int = 128,
    *,
    frame_keys: Sequence[NestedKey] = (PIXELS,),
    frame_stack: int = 3,
    scratch_dir: str | Path | None = None,
    existsok: bool = False,
    transforms: Sequence[Transform] = (),
    prefetch: int | None = None,
) -> TensorDictReplayBuffer:
    """A ``TensorDictReplayBuffer`` that stores each frame once and samples the env's stacks, then augments them.

    ``extend`` takes what a collector yields (``[T]``, or ``[workers, T]`` from a ``ParallelEnv``): the stacked
    keys at the root and under ``"next"``, ``("next", "done")``, and whatever else is to be stored.
    ``sample()`` returns the current and next stacks as the env produced them (see
    :class:`~torchrl_pqda.data.frame_stack_buffer.FrameStackWriter`). ``dumps``/``loads`` save and restore
    it, into a buffer of any capacity.

    Args:
        capacity: stored frames (FIFO): one per transition, plus one per episode for its first frame.
        batch_size: transitions per ``sample()``.
        frame_keys: the env's stacked keys (``CatFrames``' ``in_keys``, stacked on dim -3), e.g. pixels and mask.
        frame_stack: the env's ``CatFrames`` ``N``.
        scratch_dir: folder of the memmap files (``None``: a temporary folder, in ``/dev/shm`` where there is one).
        existsok: reuse ``scratch_dir`` when memmap files are left there (by a killed run): they are overwritten.
        transforms: replay-buffer transforms applied to each sampled batch, in order (e.g. random shift,
            then FBDA), after the stacks are rebuilt; the stored data is never modified.
        prefetch: number of batches sampled ahead in background threads.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> rb = make_replay_buffer(100, batch_size=4, frame_stack=3)
        >>> frames = torch.arange(6, dtype=torch.uint8).view(6, 1, 1, 1).expand(6, 3, 2, 2)  # frame i is all i
        >>> stack = lambda i: torch.cat([frames[max(j, 0)] for j in (i - 2, i - 1, i)])  # CatFrames' same padding
        >>> steps = TensorDict(pixels=torch.stack([stack(i) for i in range(5)]),
        ...                    next=TensorDict(pixels=torch.stack([stack(i + 1) for i in range(5)]),
        ...                                    done=torch.zeros(5, 1, dtype=torch.bool)), batch_size=[5])
        >>> _ = rb.extend(steps)
        >>> batch = rb.sample()
        >>> step = batch["next", "pixels"][:, -1, 0, 0].long() - 1  # the newest next frame of step i is frame i + 1
        >>> all(torch.equal(p, stack(int(i))) for p, i in zip(batch["pixels"], step))
        True
    """
    if capacity < 1 or batch_size < 1:
        raise ValueError(f"capacity and batch_size must be >= 1, got {capacity} and {batch_size}.")
    return TensorDictReplayBuffer(
        storage=FrameStackStorage(capacity, frame_keys=frame_keys, frame_stack=frame_stack, scratch_dir=scratch_dir,
                                  existsok=existsok),
        sampler=FrameStackSampler(),
        writer=FrameStackWriter(),
        batch_size=batch_size,
        transform=Compose(*transforms) if transforms else None,
        prefetch=prefetch,
    )


def select_stored(tensordict: TensorDictBase) -> TensorDictBase:
    """The keys an update reads (:data:`~torchrl_pqda.keys.STORED_KEYS`, those present) and ``"step_count"``
    (the buffer checks episode starts against it, without storing it), batch dims kept.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> td = TensorDict(pixels=torch.zeros(2, 3, 9, 4, 4), info=torch.zeros(2, 3), batch_size=[2, 3])
        >>> list(select_stored(td).keys()), select_stored(td).batch_size
        (['pixels'], torch.Size([2, 3]))
    """
    return tensordict.select(*STORED_KEYS, "step_count", strict=False)
