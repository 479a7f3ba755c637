"""A replay buffer that stores each frame once and rebuilds the frame stacks at sampling.

A frame-stacked env (``CatFrames``) writes every frame into ``k`` consecutive observations and again into the
``("next", ...)`` ones: storing stacks costs ``2k`` copies of each frame. Here a stored row holds one frame per
stacked key (the newest one of the step's next observation), and the stacks of a sampled transition are
gathered from the ``k + 1`` rows its frames live in, padded at episode starts as ``CatFrames(padding="same")``
pads them: the first frame of an episode repeats. An episode of ``T`` steps takes ``T + 1`` rows (its first
frame has a row of its own, never sampled), so ``capacity`` counts stored frames, not transitions.

Three TorchRL replay-buffer components work together (:func:`~torchrl_pqda.data.make_replay_buffer` assembles
them):

- :class:`FrameStackWriter` turns the collector's transitions (``[T]`` for one env, ``[workers, T]`` for a
  ``ParallelEnv``) into rows, keeping each worker's trajectory apart, and records for each row the absolute row
  numbers ("stamps") of the frames its stacks read;
- :class:`FrameStackSampler` draws rows uniformly among the transitions whose frames are all still stored
  (FIFO overwriting drops the oldest rows first, so checking the oldest frame is enough);
- :class:`FrameStackStorage` (a ``LazyMemmapStorage``) returns the sampled rows with the current and next
  stacks rebuilt, and reloads a dump into a buffer of another capacity.

The layout follows DrQ-v2's ``EfficientReplayBuffer`` (facebookresearch/drqv2, ``np_replay_buffer.py``), which
gathers ``frame_stack`` previous frames by index; its episode-start padding there is ``frame_stack`` stored
copies of the first frame, here one row and clamped indices. Why not TorchRL's own pieces: see
``results/bench/buffer_memory.md`` (``bench/buffer_memory.py``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey, unravel_key
from torchrl.data import LazyMemmapStorage
from torchrl.data.replay_buffers.samplers import Sampler
from torchrl.data.replay_buffers.writers import Writer

from torchrl_pqda.data.disk import check_disk_space, reserve

# the rows' bookkeeping, under one sub-tensordict that sampling never returns
STAMP = ("frame_stack", "stamp")  # int64: the row's absolute number (slot = stamp % capacity)
FRAMES = ("frame_stack", "frames")  # int64 [k + 1]: stamps of the frames t+1-k .. t+1 (same-padded)
IS_TRANSITION = ("frame_stack", "is_transition")  # bool: False for an episode's first-frame row
_LAYOUT_FILE = "frame_stack.json"
STEP_COUNT = "step_count"  # the env's StepCounter entry: read to check episode starts, never stored


class FrameStackStorage(LazyMemmapStorage):
    """Memmap storage of single frames that returns frame stacks (see the module docstring).

    Args:
        max_size: rows kept (FIFO): one per step, plus one per episode for its first frame.
        frame_keys: the stacked keys (``CatFrames``' ``in_keys``), stacked on dim -3 (``[k * c, H, W]``).
        frame_stack: ``k``, the number of stacked frames.
        scratch_dir: folder of the memmap files (``None``: a temporary folder, in ``/dev/shm`` where it exists).
        existsok: overwrite memmap files left in ``scratch_dir`` (by a killed run) instead of refusing.

    Examples:
        >>> storage = FrameStackStorage(1000, frame_keys=["pixels", "mask"], frame_stack=3)
        >>> storage.frame_stack, storage.frame_keys
        (3, ('pixels', 'mask'))
    """

    def __init__(
        self,
        max_size: int,
        *,
        frame_keys: Sequence[NestedKey] = ("pixels",),
        frame_stack: int = 3,
        scratch_dir: str | Path | None = None,
        existsok: bool = False,
    ):
        if frame_stack < 1:
            raise ValueError(f"frame_stack must be >= 1, got {frame_stack}.")
        if not frame_keys:
            raise ValueError("frame_keys must name at least one stacked key, got an empty sequence.")
        super().__init__(max_size, scratch_dir=scratch_dir, existsok=existsok)
        self.frame_keys: tuple[NestedKey, ...] = tuple(unravel_key(k) for k in frame_keys)
        self.frame_stack = int(frame_stack)

    def _init_standard(self, data: TensorDictBase) -> None:
        """LazyMemmapStorage's memmaps, then their blocks reserved on disk: a full disk fails here, naming the
        file, instead of a SIGBUS at the write that finds no block (:func:`~torchrl_pqda.data.disk.reserve`)."""
        super()._init_standard(data)
        for tensor in self._storage.values(include_nested=True, leaves_only=True):
            try:
                filename = tensor.filename
            except (AttributeError, RuntimeError):  # anonymous memory (no scratch folder): nothing on a disk
                continue
            reserve(filename, tensor.numel() * tensor.element_size())

    @property
    def _rows(self) -> TensorDictBase:
        # LazyMemmapStorage's own memmap tensordict (its `_storage` attribute; no public accessor in torchrl 0.14)
        return self._storage

    def sampleable(self, slots: torch.Tensor) -> torch.Tensor:
        """Which of the rows at ``slots`` are transitions whose ``k + 1`` frames are all still stored."""
        rows = self._rows
        oldest = rows.get(FRAMES)[slots, 0]
        return rows.get(IS_TRANSITION)[slots] & (rows.get(STAMP)[oldest % self.max_size] == oldest)

    def next_stamp(self) -> int:
        """The stamp the next written row gets: one past the newest stored row (0 when empty)."""
        if not self.initialized or len(self) == 0:
            return 0
        return int(self._rows.get(STAMP)[: len(self)].max()) + 1

    def get(self, index: int | Sequence[int] | slice | torch.Tensor) -> TensorDictBase:
        """The rows at ``index`` with each frame key's current and ``("next", key)`` stacks rebuilt."""
        if not self.initialized:
            raise RuntimeError("Cannot get rows from an empty FrameStackStorage; extend it first.")
        if isinstance(index, slice):
            index = torch.arange(len(self))[index]
        index = torch.as_tensor(index, dtype=torch.long)
        if index.ndim == 0:
            return self.get(index.reshape(1))[0]
        rows = self._rows
        out = rows.exclude("frame_stack", *self.frame_keys)[index]
        history = rows.get(FRAMES)[index] % self.max_size  # [B, k + 1] slots, oldest first
        k = self.frame_stack
        for key in self.frame_keys:
            frames = rows.get(key).as_subclass(torch.Tensor)  # [max_size, c, H, W]
            shape = (len(index), k * frames.shape[1], *frames.shape[2:])
            # index_select over contiguous frames is a row memcpy; advanced indexing was ~10x slower here
            out.set(key, torch.index_select(frames, 0, history[:, :k].reshape(-1)).view(shape))
            out.set(unravel_key(("next", key)), torch.index_select(frames, 0, history[:, 1:].reshape(-1)).view(shape))
        return out

    def dumps(self, path) -> None:
        # the dump writes through memmaps too: check the room first, so a full disk is an OSError, not a SIGBUS
        size = sum(t.numel() * t.element_size() for t in self._storage.values(include_nested=True, leaves_only=True))
        Path(path).mkdir(parents=True, exist_ok=True)
        check_disk_space({Path(path): size}, what=f"the replay buffer's dump to {str(path)!r}")
        super().dumps(path)
        layout = {"rows": len(self), "frame_keys": [list(k) if isinstance(k, tuple) else k
                                                     for k in self.frame_keys], "frame_stack": self.frame_stack}
        (Path(path) / _LAYOUT_FILE).write_text(json.dumps(layout))

    def loads(self, path) -> None:
        """Load a dump; the capacities may differ (a resumed run with a larger budget gets a larger buffer).

        With another capacity, the newest ``min(rows, max_size)`` rows are written in age order and renumbered
        from 0; rows whose frames did not fit stop being sampled.
        """
        path = Path(path)
        layout = json.loads((path / _LAYOUT_FILE).read_text())
        keys = tuple(unravel_key(tuple(k) if isinstance(k, list) else k) for k in layout["frame_keys"])
        if keys != self.frame_keys or layout["frame_stack"] != self.frame_stack:
            raise ValueError(
                f"{str(path)!r} stores frame_keys={keys} with frame_stack={layout['frame_stack']}, but this "
                f"storage has frame_keys={self.frame_keys} with frame_stack={self.frame_stack}."
            )
        saved = TensorDict.load_memmap(path)
        if saved.shape[0] == self.max_size:
            super().loads(path)
            return
        n = layout["rows"]
        order = saved.get(STAMP)[:n].argsort()[-self.max_size:]  # oldest kept row first
        offset = int(saved.get(STAMP)[order[0]]) if len(order) else 0
        self._empty()
        for chunk in order.split(4096):  # bounded RAM for a large dump
            rows = saved[chunk]
            rows.set(STAMP, rows.get(STAMP) - offset)
            rows.set(FRAMES, rows.get(FRAMES) - offset)  # frames that were not kept become negative: unsampled
            self.set(rows.get(STAMP), rows)


class FrameStackWriter(Writer):
    """Writes transitions as single-frame rows of a :class:`FrameStackStorage` (see the module docstring).

    ``extend`` takes a ``[T]`` tensordict (one env) or ``[workers, T]`` (a ``ParallelEnv``'s collector batch,
    worker-major as TorchRL lays it out), each worker's steps in time order, with every frame key at the root
    and under ``"next"`` (the env's stacks) and ``done_key``. It stores each step's newest next frame and the
    other entries as they are; a worker's step starts an episode when its previous step was done (or it is
    the first step of that worker this writer sees, also after ``loads``: a resumed collector resets its envs).
    When the data has the env's ``"step_count"``, the episode starts it implies are checked against it (it
    is not stored).
    ``extend`` returns the slot of each step's row, shaped like the data.

    Args:
        done_key: the end-of-episode flag of a step.
    """

    def __init__(self, done_key: NestedKey = ("next", "done")):
        super().__init__()
        self.done_key = unravel_key(done_key)
        self._next_stamp = 0
        self._tails: torch.Tensor | None = None  # [workers, k] stamps of each open episode's last k frames
        self._open: torch.Tensor | None = None  # [workers] bool: the worker is inside an episode

    def register_storage(self, storage) -> None:
        if not isinstance(storage, FrameStackStorage):
            raise TypeError(f"FrameStackWriter needs a FrameStackStorage, got {type(storage).__name__}.")
        super().register_storage(storage)

    def add(self, data: TensorDictBase) -> torch.Tensor:
        return self.extend(data.unsqueeze(0))[0]

    def extend(self, data: TensorDictBase) -> torch.Tensor:
        storage: FrameStackStorage = self._storage
        if data.ndim not in (1, 2) or data.numel() == 0:
            raise ValueError(f"Expected a [T] or [workers, T] batch of transitions, got batch_size {data.shape}.")
        steps = data if data.ndim == 2 else data.unsqueeze(0)
        workers, horizon = steps.shape
        k = storage.frame_stack
        if self._open is None or len(self._open) != workers:
            if self._open is not None and self._open.any():
                raise ValueError(f"Got a batch of {workers} workers while {len(self._open)} episodes are open.")
            self._open = torch.zeros(workers, dtype=torch.bool)
            self._tails = torch.zeros(workers, k, dtype=torch.long)
        starts = self._episode_starts(steps)  # [workers, T]

        # rows in time-major order: at step t, for each worker, [its first-frame row,] its transition row
        starts_tm = starts.T.reshape(-1)
        last_row = torch.cumsum(1 + starts_tm.long(), 0) - 1
        stamps = self._next_stamp + last_row  # [T * workers] stamps of the transition rows
        n_rows = int(last_row[-1]) + 1
        if n_rows > storage.max_size:
            raise ValueError(f"One extend of {n_rows} rows would overwrite itself in a storage of {storage.max_size}.")
        frames = torch.empty(n_rows, k + 1, dtype=torch.long)
        tails = self._tails.clone()
        for t in range(horizon):  # each row's frame history continues its worker's previous one
            new, start = stamps[t * workers:(t + 1) * workers], starts[:, t]
            tails[start] = (new[start] - 1).unsqueeze(1).expand(-1, k)  # same padding: the first frame repeats
            history = torch.cat([tails, new.unsqueeze(1)], 1)
            frames[last_row[t * workers:(t + 1) * workers]] = history
            tails = history[:, 1:]
        first_rows = last_row[starts_tm] - 1
        frames[first_rows] = (self._next_stamp + first_rows).unsqueeze(1).expand(-1, k + 1)

        flat = steps.transpose(0, 1).reshape(-1)  # time-major, like the rows
        next_frame_keys = [unravel_key(("next", key)) for key in storage.frame_keys]
        others = flat.exclude(*storage.frame_keys, *next_frame_keys, STEP_COUNT)
        rows = others.new_zeros(n_rows)
        rows[last_row] = others
        for key, next_key in zip(storage.frame_keys, next_frame_keys):
            c = self._frame_channels(flat, key, k)
            frame = torch.empty(n_rows, c, *flat.get(key).shape[-2:], dtype=flat.get(key).dtype)
            frame[last_row] = flat.get(next_key)[..., -c:, :, :]
            frame[first_rows] = flat.get(key)[starts_tm][..., -c:, :, :]
            rows.set(key, frame)
        rows.set(STAMP, self._next_stamp + torch.arange(n_rows))
        rows.set(FRAMES, frames)
        is_transition = torch.ones(n_rows, dtype=torch.bool)
        is_transition[first_rows] = False
        rows.set(IS_TRANSITION, is_transition)

        storage.set(rows.get(STAMP) % storage.max_size, rows)
        self._next_stamp += n_rows
        self._tails = tails
        self._open = ~steps.get(self.done_key).reshape(workers, horizon)[:, -1].bool()
        slots = (stamps % storage.max_size).reshape(horizon, workers).T
        return slots if data.ndim == 2 else slots[0]

    def _episode_starts(self, steps: TensorDictBase) -> torch.Tensor:
        if self.done_key not in steps.keys(True):
            raise KeyError(f"FrameStackWriter needs {self.done_key!r} to split episodes; got {list(steps.keys(True))}.")
        done = steps.get(self.done_key).reshape(*steps.shape).bool()
        starts = torch.cat([~self._open.unsqueeze(1), done[:, :-1]], 1)
        if STEP_COUNT in steps:
            first = steps.get(STEP_COUNT).reshape(*steps.shape) == 0
            if not torch.equal(first, starts):
                w, t = (first != starts).nonzero()[0].tolist()
                raise ValueError(
                    f"Worker {w}, step {t}: step_count says {'a' if first[w, t] else 'no'} new episode, the "
                    f"previous done says {'a' if starts[w, t] else 'no'} new episode. Extend each worker's steps "
                    "in order, without gaps (a loaded buffer expects its envs to start new episodes)."
                )
        return starts

    @staticmethod
    def _frame_channels(flat: TensorDictBase, key: NestedKey, k: int) -> int:
        if key not in flat.keys(True):
            raise KeyError(f"FrameStackWriter expected the stacked key {key!r}; got {list(flat.keys(True))}.")
        channels = flat.get(key).shape[-3]
        if channels % k:
            raise ValueError(f"{key!r} has {channels} channels on dim -3, not a multiple of frame_stack={k}.")
        return channels // k

    def _empty(self, empty_write_count: bool = True) -> None:
        self._next_stamp, self._open, self._tails = 0, None, None

    def dumps(self, path) -> None:
        Path(path).mkdir(exist_ok=True)  # the rows' stamps hold the writer's position

    def loads(self, path) -> None:
        # the storage is loaded first (ReplayBuffer.loads); a loaded buffer's envs start new episodes
        self._next_stamp, self._open, self._tails = self._storage.next_stamp(), None, None

    def state_dict(self) -> dict[str, Any]:
        return {"next_stamp": self._next_stamp}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self._next_stamp, self._open, self._tails = state_dict["next_stamp"], None, None


class FrameStackSampler(Sampler):
    """Uniform over the transitions of a :class:`FrameStackStorage` whose frames are all still stored.

    Draws rows uniformly and redraws those that are not sampleable (episode-first rows, about one per episode,
    and the few oldest rows whose earliest frames were overwritten), so the batch is uniform over the rest.
    """

    max_rounds = 100  # redraw rounds before giving up (each keeps ~99% of its draws in a filled buffer)

    def sample(self, storage: FrameStackStorage, batch_size: int) -> tuple[torch.Tensor, dict]:
        if not isinstance(storage, FrameStackStorage):
            raise TypeError(f"FrameStackSampler needs a FrameStackStorage, got {type(storage).__name__}.")
        if len(storage) == 0:
            raise RuntimeError("Cannot sample from an empty storage.")
        picked: list[torch.Tensor] = []
        missing = batch_size
        for _ in range(self.max_rounds):
            slots = torch.randint(0, len(storage), (missing,), generator=self._rng)
            slots = slots[storage.sampleable(slots)]
            picked.append(slots)
            missing -= len(slots)
            if missing <= 0:
                return torch.cat(picked)[:batch_size], {}
        raise RuntimeError(
            f"Drew {self.max_rounds} rounds from {len(storage)} rows and found {batch_size - missing} of "
            f"{batch_size} sampleable transitions: the buffer holds (almost) no transition with its frames."
        )

    def _empty(self) -> None:
        return

    def dumps(self, path) -> None:
        Path(path).mkdir(exist_ok=True)

    def loads(self, path) -> None:
        return

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        return
