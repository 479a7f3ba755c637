"""The training loop's reporting, for the recipe and users' own loops: loggers, metric averages, eval videos.

(Checkpoints and resume are in :mod:`torchrl_pqda.runner.checkpoint`.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = ["log_video_file", "make_logger", "metrics_mean", "record_video", "write_video"]


@torch.no_grad()
def record_video(env: EnvBase, policy, path: str | Path, fps: int = 25) -> None:
    """Run one deterministic episode and write its newest frames (the last RGB of each stack) to an mp4."""
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(max_steps=100_000, policy=policy, break_when_any_done=True)
    env.close()
    write_video(rollout["next", "pixels"][..., -3:, :, :].permute(0, 2, 3, 1).cpu().numpy(), path, fps)


def log_video_file(logger, name: str, path: str | Path, step: int) -> bool:
    """Send an mp4 already on disk to a wandb logger (as a ``wandb.Video`` from the file: no moviepy needed);
    returns whether it was sent. Other loggers keep the file where it is (``run_dir``)."""
    from torchrl.record.loggers import WandbLogger

    if not isinstance(logger, WandbLogger):
        return False
    import wandb

    logger.log_metrics({name: wandb.Video(str(path), format="mp4")}, step=step)
    return True


def write_video(frames: np.ndarray, path: str | Path, fps: int = 25) -> None:
    """Write ``[T, H, W, 3]`` uint8 RGB frames to an mp4 (OpenCV, no torchvision)."""
    import cv2

    _t, h, w, _ = frames.shape
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    for frame in frames:
        writer.write(cv2.cvtColor(np.ascontiguousarray(frame), cv2.COLOR_RGB2BGR))
    writer.release()


def make_logger(backend: str, run_dir: str | Path, project: str, config: dict | None = None,
                group: str | None = None):
    """A TorchRL logger writing under ``run_dir`` (``csv``, ``tensorboard``, or offline ``wandb``).

    A wandb run is named after ``run_dir`` and put in ``group`` (the recipe's: ``<preset>-<task>``, so a sweep's
    seeds sit together); its files go to ``run_dir/wandb``. Close the logger (``logger.close()``, TorchRL's,
    which finishes the wandb run) before the next run starts in the same process: hydra's basic launcher and
    joblib's worker processes run several jobs one after the other in one process.

    Examples:
        >>> import tempfile
        >>> logger = make_logger("csv", tempfile.mkdtemp() + "/sac-cartpole-swingup-s0", "torchrl-pqda")
        >>> logger.log_scalar("eval/return_train", 1.0, step=8)
        >>> logger.close()
    """
    import os

    from torchrl.record.loggers import get_logger

    backends = ("csv", "tensorboard", "wandb")
    if backend not in backends:
        raise ValueError(f"logger.backend must be one of {backends}, got {backend!r}.")
    run_dir = Path(run_dir)
    if backend == "wandb":
        os.environ.setdefault("WANDB_MODE", "offline")  # offline unless the user chose otherwise
        # torchrl's get_logger hands wandb.init only what is under wandb_kwargs; its log_dir is wandb's dir
        return get_logger("wandb", logger_name=str(run_dir), experiment_name=run_dir.name,
                          wandb_kwargs={"project": project, "config": config, "group": group})
    return get_logger(backend, logger_name=str(run_dir.parent), experiment_name=run_dir.name)


def metrics_mean(history: list[dict[str, float]]) -> dict[str, float]:
    """Average a list of per-update metric dicts (keys may differ between updates).

    Examples:
        >>> metrics_mean([{"loss": 1.0, "q": 2.0}, {"loss": 3.0}])
        {'loss': 2.0, 'q': 2.0}
    """
    keys = {k for m in history for k in m}
    return {k: float(np.mean([m[k] for m in history if k in m])) for k in sorted(keys)}
