"""Mask quality during training: foreground share, IoU against the ground truth, the picture and its logging."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import RandomPolicy
from torchrl.record.loggers import CSVLogger, TensorboardLogger

from torchrl_pqda.envs import make_env
from torchrl_pqda.evaluation.mask_quality import (
    MaskMonitor,
    log_image,
    mask_fraction,
    mask_image,
    mask_iou,
    mask_report,
    with_reference_mask,
)
from torchrl_pqda.transforms import GMMMaskTransform, GTMaskTransform


def test_fraction_and_iou_per_frame():
    a = torch.zeros(3, 2, 4, 4, dtype=torch.uint8)
    b = torch.zeros_like(a)
    a[0, 0, :2] = 1  # 8 pixels
    b[0, 0, :1] = 1  # 4 of them
    a[1, 1] = 1
    assert torch.allclose(mask_fraction(a), torch.tensor([[0.5, 0.0], [0.0, 1.0], [0.0, 0.0]]))
    iou = mask_iou(a, b)
    assert iou.shape == (3, 2)
    assert iou[0, 0] == 0.5 and iou[1, 1] == 0.0
    assert iou[0, 1] == 1.0  # both empty: they agree
    with pytest.raises(ValueError, match="one shape"):
        mask_iou(a, b[..., :2])
    with pytest.raises(ValueError, match=r"\[\.\.\., H, W\]"):
        mask_fraction(torch.zeros(4))


def test_mask_image_rows_are_frames_then_masks():
    frames = torch.randint(0, 256, (9, 3, 6, 5), dtype=torch.uint8)
    masks = torch.zeros(9, 6, 5, dtype=torch.uint8)
    masks[:, :3] = 1
    img = mask_image(frames, masks, reference=1 - masks, count=3)  # frames 0, 4, 8
    assert img.shape == (3, 18, 15) and img.dtype == torch.uint8
    assert torch.equal(img[:, :6, 5:10], frames[4])
    assert (img[:, 6:9] == 255).all() and (img[:, 9:12] == 0).all()  # mask row: top half white
    assert (img[:, 12:15] == 0).all() and (img[:, 15:18] == 255).all()  # reference row: the other half
    assert mask_image(frames[:2], masks[:2]).shape == (3, 12, 10)  # fewer frames than count, no reference
    with pytest.raises(ValueError, match="frames"):
        mask_image(frames[:, :1], masks)


def test_log_image_png_for_csv(tmp_path):
    img = torch.randint(0, 256, (3, 8, 12), dtype=torch.uint8)
    path = log_image(CSVLogger("run", log_dir=str(tmp_path)), "mask/examples", img, step=7)
    assert path.name == "mask_examples_7.png"
    assert np.array_equal(cv2.imread(str(path))[..., ::-1], img.permute(1, 2, 0).numpy())
    with pytest.raises(TypeError, match="csv, tensorboard and wandb"):
        log_image(object(), "x", img, 0)
    with pytest.raises(ValueError, match="uint8"):
        log_image(CSVLogger("run", log_dir=str(tmp_path)), "x", img.float(), 0)


def test_log_image_tensorboard_event(tmp_path):
    pytest.importorskip("tensorboard")  # the optional [tensorboard] extra
    tb = TensorboardLogger("tb", log_dir=str(tmp_path))
    assert log_image(tb, "mask/examples", torch.zeros(3, 8, 12, dtype=torch.uint8), step=7) is None
    tb.experiment.flush()
    assert any(p.name.startswith("events") for p in (tmp_path / "tb").rglob("*"))


def test_report_measures_the_env_masks_against_segmentation(tmp_path):
    # With the ground truth as the mask, the report must find a perfect IoU; the GMM mask is measured the same way.
    gt = with_reference_mask(make_env("cartpole-swingup", render_quality="fast", frame_stack=2, mask=GTMaskTransform))
    report, image = mask_report(gt, RandomPolicy(gt.action_spec), steps=12, skip=2)
    assert report["iou"] == 1.0 and report["fraction"] == report["fraction_reference"] > 0
    assert image.shape == (3, 3 * 84, 4 * 84)


def test_monitor_logs_collected_share_and_a_report_every_n_evaluations(tmp_path):
    logger = CSVLogger("run", log_dir=str(tmp_path))
    monitor = MaskMonitor(lambda: make_env("cartpole-swingup", render_quality="fast", frame_stack=2,
                                           mask=GMMMaskTransform), report_every=2, report_steps=30)
    batch = TensorDict({("next", "mask"): torch.zeros(4, 2, 8, 8, dtype=torch.uint8)}, batch_size=[4])
    batch["next", "mask"][:2, -1] = 1  # newest frame all foreground in half the batch; older frames ignored
    monitor.collected(batch)
    monitor.evaluated(logger, None, step=10)  # first evaluation: share only (a None policy would fail a report)
    monitor.collected(TensorDict({}, batch_size=[4]))  # no mask: nothing recorded
    env = make_env("cartpole-swingup", render_quality="fast", frame_stack=2)
    monitor.evaluated(logger, RandomPolicy(env.action_spec), step=20)  # second: the report
    scalars = logger.experiment.scalars
    assert scalars["mask/fraction_collected"] == [(10, 0.5)]  # nothing collected before step 20
    assert [s for s, _ in scalars["mask/iou"]] == [20] and 0 <= scalars["mask/iou"][0][1] <= 1
    assert {"mask/fraction", "mask/fraction_reference"} <= set(scalars)
    assert (tmp_path / "run" / "images" / "mask_examples_20.png").is_file()
    with pytest.raises(ValueError, match="report_every"):
        MaskMonitor(report_every=-1)
    with pytest.raises(ValueError, match="report_steps must be > 10"):
        MaskMonitor(report_every=1, report_steps=10)  # refused when built, not at the first report
