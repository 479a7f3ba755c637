"""Pieces of the training loop a user may reuse: loggers, run checkpoints (and resume), eval videos."""

from __future__ import annotations

import json
import random
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_pqda.modules.agent import PixelSAC, save_agent_checkpoint


@torch.no_grad()
def record_video(env: EnvBase, policy, path: str | Path, fps: int = 25) -> None:
    """Run one deterministic episode and write its newest frames (the last RGB of each stack) to an mp4."""
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(max_steps=100_000, policy=policy, break_when_any_done=True)
    env.close()
    write_video(rollout["next", "pixels"][..., -3:, :, :].permute(0, 2, 3, 1).cpu().numpy(), path, fps)


def write_video(frames: np.ndarray, path: str | Path, fps: int = 25) -> None:
    """Write ``[T, H, W, 3]`` uint8 RGB frames to an mp4 (OpenCV, no torchvision)."""
    import cv2

    _t, h, w, _ = frames.shape
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    for frame in frames:
        writer.write(cv2.cvtColor(np.ascontiguousarray(frame), cv2.COLOR_RGB2BGR))
    writer.release()


def make_logger(backend: str, run_dir: str | Path, project: str, config: dict | None = None):
    """A TorchRL logger writing under ``run_dir`` (``csv``, ``tensorboard``, or offline ``wandb``)."""
    import os

    from torchrl.record.loggers import get_logger

    backends = ("csv", "tensorboard", "wandb")
    if backend not in backends:
        raise ValueError(f"logger.backend must be one of {backends}, got {backend!r}.")
    run_dir = Path(run_dir)
    kwargs: dict[str, Any] = {}
    if backend == "wandb":
        os.environ.setdefault("WANDB_MODE", "offline")  # offline unless the user chose otherwise
        kwargs = {"project": project, "config": config, "save_dir": str(run_dir)}
    return get_logger(backend, logger_name=str(run_dir.parent), experiment_name=run_dir.name, **kwargs)


def rng_state() -> dict:
    return {
        "torch": torch.get_rng_state(),
        "numpy": np.random.get_state(),
        "python": random.getstate(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else None,
    }


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    if state.get("cuda") is not None and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def sampling_generators(replay_buffer) -> list[torch.Generator]:
    """The own generators of a buffer's sampling-time transforms (augmentation RNG), in transform order."""
    from torchrl_pqda.transforms import SamplingTransform

    transform = getattr(replay_buffer, "_transform", None)
    transforms = getattr(transform, "transforms", [transform] if transform is not None else [])
    return [t.generator for t in transforms if isinstance(t, SamplingTransform)]


def save_run(run_dir: Path, agent: PixelSAC, cfg: dict, counters: dict, replay_buffer=None) -> Path:
    """Checkpoint a run: agent (+ optimisers, targets, alpha), counters, RNG states and the replay buffer.

    RNG states are torch's, numpy's, python's and those of the buffer's augmentation transforms.

    The checkpoint is written to a temporary file and renamed, so a run killed mid-save keeps the previous
    one. The buffer goes to ``run_dir/buffer`` (its memmap files; large).
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    if replay_buffer is not None:
        tmp_buffer = run_dir / "buffer.tmp"
        shutil.rmtree(tmp_buffer, ignore_errors=True)
        replay_buffer.dumps(tmp_buffer)
        shutil.rmtree(run_dir / "buffer", ignore_errors=True)
        tmp_buffer.rename(run_dir / "buffer")
    path = run_dir / "checkpoint.pt"
    tmp = run_dir / "checkpoint.pt.tmp"
    rng = {**rng_state(), "sampling": [g.get_state() for g in sampling_generators(replay_buffer)]}
    save_agent_checkpoint(tmp, agent, cfg, extra={"counters": counters, "rng": rng,
                                                   "has_buffer": replay_buffer is not None})
    tmp.replace(path)
    return path


def refill_buffer(replay_buffer, path: Path) -> int:
    """Extend ``replay_buffer`` with the transitions a ``dumps`` folder holds; returns how many.

    Unlike ``replay_buffer.loads``, the two capacities may differ (a resumed run with a larger frame budget
    gets a larger buffer): the stored transitions are read from the memmap files and written again.
    """
    meta = json.loads((path / "storage" / "storage_metadata.json").read_text())
    stored = TensorDict.load_memmap(path / "storage")[: meta["len"]]
    if len(stored) > replay_buffer.storage.max_size:
        raise ValueError(
            f"{str(path)!r} holds {len(stored)} transitions, more than the buffer's capacity "
            f"{replay_buffer.storage.max_size}; raise buffer.capacity to resume."
        )
    if len(stored):
        replay_buffer.extend(stored.exclude("index"))
    return len(stored)


def load_run(run_dir: Path, agent: PixelSAC, replay_buffer=None) -> dict:
    """Restore what :func:`save_run` wrote into ``agent`` (and ``replay_buffer``); returns the counters."""
    path = run_dir / "checkpoint.pt"
    if not path.is_file():
        raise FileNotFoundError(f"resume=true but there is no checkpoint at {str(path)!r}.")
    ckpt = torch.load(path, map_location=next(agent.parameters()).device, weights_only=False)
    agent.load_full_state_dict(ckpt["agent"])
    if replay_buffer is not None and ckpt.get("has_buffer"):
        refill_buffer(replay_buffer, run_dir / "buffer")
    set_rng_state(ckpt["rng"])
    for generator, state in zip(sampling_generators(replay_buffer), ckpt["rng"].get("sampling", [])):
        generator.set_state(state)
    return ckpt["counters"]


def metrics_mean(history: list[dict[str, float]]) -> dict[str, float]:
    """Average a list of per-update metric dicts (keys may differ between updates)."""
    keys = {k for m in history for k in m}
    return {k: float(np.mean([m[k] for m in history if k in m])) for k in sorted(keys)}
