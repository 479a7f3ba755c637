"""Mask quality during training: the share of each frame marked foreground, the IoU against MuJoCo's segmentation,
and a picture of a few masks with their frames for the logger.

A mask that silently fails (all background, all foreground, the floor instead of the agent) silently turns FBDA
into noise, so the recipe logs these through :class:`MaskMonitor` (``mask.report_every``): :func:`mask_fraction`
of the masks it stores, and, every few evaluations, :func:`mask_report` on a short rollout of the current policy in
an env that also renders the ground truth, with :func:`mask_image` sent to the logger by :func:`log_image`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from tensordict.utils import NestedKey
from torchrl.envs import EnvBase, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_pqda import keys
from torchrl_pqda.transforms.gt_mask import GTMaskTransform

__all__ = [
    "REFERENCE_KEY",
    "MaskMonitor",
    "log_image",
    "log_mask_report",
    "mask_fraction",
    "mask_image",
    "mask_iou",
    "mask_report",
    "with_reference_mask",
]

#: where :func:`make_report_env` writes the ground-truth mask of the newest frame.
REFERENCE_KEY: str = "mask_reference"


def mask_fraction(mask: torch.Tensor) -> torch.Tensor:
    """The share of each frame's pixels marked foreground: ``[..., H, W]`` {0, 1} -> ``[...]`` float32.

    Examples:
        >>> m = torch.zeros(2, 4, 4, dtype=torch.uint8)
        >>> m[1, :2] = 1
        >>> mask_fraction(m)
        tensor([0.0000, 0.5000])
    """
    if mask.ndim < 2:
        raise ValueError(f"mask_fraction expects masks [..., H, W], got shape {tuple(mask.shape)}.")
    return mask.bool().float().mean((-2, -1))


def mask_iou(mask: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
    """Per-frame intersection over union of two ``[..., H, W]`` {0, 1} masks; 1 where both are empty.

    Examples:
        >>> a = torch.tensor([[1, 1], [0, 0]])
        >>> mask_iou(a, torch.tensor([[1, 0], [0, 0]])), mask_iou(a * 0, a * 0)
        (tensor(0.5000), tensor(1.))
    """
    if mask.shape != reference.shape:
        raise ValueError(f"mask_iou needs masks of one shape, got {tuple(mask.shape)} and {tuple(reference.shape)}.")
    a, b = mask.bool(), reference.bool()
    inter = (a & b).sum((-2, -1)).float()
    union = (a | b).sum((-2, -1)).float()
    return torch.where(union > 0, inter / union.clamp_min(1), torch.ones_like(union))


def mask_image(frames: torch.Tensor, masks: torch.Tensor, reference: torch.Tensor | None = None,
               count: int = 4) -> torch.Tensor:
    """A uint8 ``[3, rows * H, count * W]`` picture: ``count`` frames evenly spaced, their masks below (white is
    foreground), and the reference masks below those when given.

    Args:
        frames: uint8 RGB ``[T, 3, H, W]`` (the newest frame of each stack).
        masks: ``[T, H, W]`` {0, 1}.
        reference: ``[T, H, W]`` {0, 1} or ``None``.
        count: frames shown (fewer if ``T`` is smaller).

    Examples:
        >>> frames = torch.zeros(10, 3, 8, 8, dtype=torch.uint8)
        >>> mask_image(frames, torch.ones(10, 8, 8), torch.zeros(10, 8, 8)).shape
        torch.Size([3, 24, 32])
    """
    if frames.ndim != 4 or frames.shape[1] != 3 or masks.shape != (frames.shape[0], *frames.shape[2:]):
        raise ValueError(
            f"mask_image expects frames [T, 3, H, W] and masks [T, H, W], got {tuple(frames.shape)} and "
            f"{tuple(masks.shape)}."
        )
    idx = torch.linspace(0, frames.shape[0] - 1, min(count, frames.shape[0])).round().long()
    rows = [frames[idx].to(torch.uint8)]
    for m in (masks, reference):
        if m is not None:
            rows.append((m[idx].bool().to(torch.uint8) * 255)[:, None].expand(-1, 3, -1, -1))
    grid = torch.stack(rows)  # [rows, n, 3, H, W]
    r, n, c, h, w = grid.shape
    return grid.permute(2, 0, 3, 1, 4).reshape(c, r * h, n * w)


def log_image(logger, name: str, image: torch.Tensor, step: int) -> Path | None:
    """Send a uint8 ``[3, H, W]`` image to a TorchRL logger: tensorboard and wandb images, a PNG for csv.

    TorchRL's loggers have no image method; this writes through each one's experiment object. Returns the PNG's
    path for the csv logger (``<log dir>/images/<name>_<step>.png``), ``None`` otherwise.
    """
    from torchrl.record.loggers import CSVLogger, TensorboardLogger, WandbLogger

    if image.dtype != torch.uint8 or image.ndim != 3 or image.shape[0] != 3:
        raise ValueError(f"log_image expects a uint8 [3, H, W] image, got {image.dtype} {tuple(image.shape)}.")
    hwc = image.permute(1, 2, 0).cpu().numpy()
    if isinstance(logger, TensorboardLogger):
        logger.experiment.add_image(name, image.cpu(), global_step=step)
        return None
    if isinstance(logger, WandbLogger):
        import wandb

        logger.log_metrics({name: wandb.Image(hwc)}, step=step)
        return None
    if isinstance(logger, CSVLogger):
        import cv2

        path = Path(logger.experiment.log_dir) / "images" / f"{name.replace('/', '_')}_{step}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(path), np.ascontiguousarray(hwc[..., ::-1]))
        return path
    raise TypeError(f"log_image supports TorchRL's csv, tensorboard and wandb loggers, got {type(logger).__name__}.")


def with_reference_mask(env: EnvBase) -> TransformedEnv:
    """``env`` (one pixel dm_control env, e.g. from ``make_env``) plus the ground truth of each newest frame at
    :data:`REFERENCE_KEY`, from MuJoCo's segmentation render (one more render per frame).

    Examples:
        >>> from torchrl_pqda.envs import make_env
        >>> from torchrl_pqda.transforms import GMMMaskTransform
        >>> env = with_reference_mask(make_env("cartpole-swingup", render_quality="fast", mask=GMMMaskTransform))
        >>> td = env.rollout(2)
        >>> td["mask"].shape, td[REFERENCE_KEY].shape
        (torch.Size([2, 3, 84, 84]), torch.Size([2, 1, 84, 84]))
    """
    reference = GTMaskTransform(out_keys=[REFERENCE_KEY])
    if isinstance(env, TransformedEnv):
        return env.append_transform(reference)
    return TransformedEnv(env, reference)


@torch.no_grad()
def mask_report(
    env: EnvBase,
    policy,
    steps: int,
    skip: int = 10,
    mask_key: NestedKey = keys.MASK,
    reference_key: NestedKey | None = REFERENCE_KEY,
    count: int = 4,
) -> tuple[dict[str, float], torch.Tensor]:
    """Roll ``policy`` out (sampling actions, as in collection) and measure the masks the env writes.

    The env's mask model starts fresh with it, as a new env's would: the report says how the method does on the
    current policy's motion, not what the training envs' models have learnt so far.

    Args:
        env: one env writing stacked ``pixels`` and masks at ``mask_key`` (and the reference at
            ``reference_key``, as :func:`with_reference_mask` adds).
        policy: the actor (any TorchRL policy over the env's observation).
        steps: agent steps rolled out (episodes end and reset within them).
        skip: first frames not scored (the mask model's warm-up).
        mask_key, reference_key: where the masks are; ``reference_key=None``: fraction only.
        count: frames in the picture.

    Returns:
        ``{"fraction": ..., "fraction_reference": ..., "iou": ...}`` over the scored frames (the IoU pooled:
        intersections over unions, summed over frames) and :func:`mask_image` of them.
    """
    if steps <= skip:
        raise ValueError(f"mask_report needs steps > skip, got steps={steps}, skip={skip}.")
    with set_exploration_type(ExplorationType.RANDOM):
        td = env.rollout(steps, policy=policy, break_when_any_done=False)
    nxt = td["next"][skip:]
    frames = nxt[keys.PIXELS][:, -3:]
    masks = nxt[mask_key][:, -1].bool()
    report = {"fraction": mask_fraction(masks).mean().item()}
    reference = None
    if reference_key is not None:
        reference = nxt[reference_key][:, -1].bool()
        report["fraction_reference"] = mask_fraction(reference).mean().item()
        report["iou"] = (masks & reference).sum().item() / max((masks | reference).sum().item(), 1)
    return report, mask_image(frames, masks, reference, count)


def log_mask_report(logger, env: EnvBase, policy, steps: int, step: int, skip: int = 10) -> dict[str, float]:
    """:func:`mask_report` on ``with_reference_mask(env)``, logged as ``mask/<name>`` scalars and a
    ``mask/examples`` image (:func:`log_image`); closes the env. Returns the report."""
    env = with_reference_mask(env)
    try:
        report, image = mask_report(env, policy, steps, skip)
    finally:
        env.close()
    for name, value in report.items():
        logger.log_scalar(f"mask/{name}", value, step=step)
    log_image(logger, "mask/examples", image, step)
    return report


class MaskMonitor:
    """What a training loop logs about its masks (the recipe's ``mask.report_every``).

    Call :meth:`collected` with each collected batch and :meth:`evaluated` after each evaluation: the latter logs
    ``mask/fraction_collected`` (the mean foreground share of the newest masks collected since the previous
    evaluation: the masks the buffer stores) and, every ``report_every`` evaluations, a :func:`log_mask_report`
    of ``report_steps`` steps on a new env from ``make_env`` (``mask/iou``, ``mask/fraction``,
    ``mask/fraction_reference``, the ``mask/examples`` image).

    Args:
        make_env: ``() -> env`` with the run's mask (one pixel dm_control env); ``None``: no report.
        report_every: evaluations between reports; 0: never.
        report_steps: agent steps of each report's rollout.
        mask_key: the collected masks' key under ``"next"``.
    """

    SKIP = 10  # first frames of a report's rollout not scored (the fresh mask model's warm-up)

    def __init__(self, make_env=None, report_every: int = 0, report_steps: int = 200, mask_key: NestedKey = keys.MASK):
        if report_every < 0:
            raise ValueError(f"report_every must be >= 0, got {report_every}.")
        if report_every and report_steps <= self.SKIP:
            raise ValueError(
                f"report_steps must be > {self.SKIP} (the frames a report does not score), got {report_steps}."
            )
        self.make_env, self.report_every, self.report_steps = make_env, report_every, report_steps
        self.mask_key = mask_key
        self._fractions: list[float] = []
        self._evaluations = 0

    def collected(self, batch) -> None:
        """Records the foreground share of the batch's newest masks (nothing when it has none)."""
        mask = batch.get(("next", self.mask_key), None)
        if mask is not None:
            self._fractions.append(mask_fraction(mask[..., -1, :, :]).mean().item())

    def evaluated(self, logger, policy, step: int) -> None:
        """Logs the collected masks' share and, every ``report_every``-th call, a report."""
        self._evaluations += 1
        if self._fractions:
            logger.log_scalar("mask/fraction_collected", float(np.mean(self._fractions)), step=step)
            self._fractions = []
        if self.make_env is not None and self.report_every and self._evaluations % self.report_every == 0:
            log_mask_report(logger, self.make_env(), policy, self.report_steps, step, skip=self.SKIP)
