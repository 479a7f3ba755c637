"""Write a preview grid of the sampling-time augmentations: ``results/augment/preview.png``.

Usage:
    MUJOCO_GL=egl .venv/bin/python recipes/preview_augment.py [--out results/augment] [--samples 4]

Rows are samples (dm_control cartpole/walker frames with ground-truth segmentation masks: foreground = geoms
whose body is not the world body); columns: original, mask, FBDA (matrix jitter, the default), FBDA (exact HSV
jitter, same parameters and background), random overlay, background-only replacement. Only the last of the
stacked frames is shown.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

import torchrl_pqda  # noqa: F401 - sets MUJOCO_GL before dm_control loads
from torchrl_pqda.data.backgrounds import default_background
from torchrl_pqda.transforms.fbda import FBDATransform
from torchrl_pqda.transforms.fbda_ablations import BackgroundReplace
from torchrl_pqda.transforms.random_overlay import RandomOverlay


def render_frames(n: int, k: int = 3, size: int = 84) -> tuple[np.ndarray, np.ndarray]:
    """``n`` stacked observations from dm_control: pixels uint8 [n, 3k, H, W], masks uint8 [n, k, H, W]."""
    from dm_control import suite

    pixels, masks = [], []
    tasks = [("cartpole", "swingup"), ("walker", "walk")]
    for i in range(n):
        env = suite.load(*tasks[i % len(tasks)], task_kwargs={"random": i})
        env.reset()
        spec = env.action_spec()
        rng = np.random.default_rng(i)
        for _ in range(10 + 5 * i):
            env.step(rng.uniform(spec.minimum, spec.maximum))
        fr, ms = [], []
        for _ in range(k):
            env.step(rng.uniform(spec.minimum, spec.maximum))
            ph = env.physics
            fr.append(ph.render(size, size, camera_id=0).transpose(2, 0, 1))
            seg = ph.render(size, size, camera_id=0, segmentation=True)
            geom, objtype = seg[..., 0], seg[..., 1]
            body = np.where(geom >= 0, ph.model.geom_bodyid[np.clip(geom, 0, None)], 0)
            ms.append(((objtype == 5) & (body != 0)).astype(np.uint8))
        pixels.append(np.concatenate(fr))
        masks.append(np.stack(ms))
    return np.stack(pixels), np.stack(masks)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/augment", help="folder: the picture is <out>/preview.png")
    parser.add_argument("--samples", type=int, default=4)
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pixels, masks = render_frames(args.samples)
    td = TensorDict(pixels=torch.from_numpy(pixels), mask=torch.from_numpy(masks), batch_size=[args.samples])
    bg = default_background(pool_size=256)
    cols = {"original": td["pixels"], "mask": td["mask"].repeat_interleave(3, 1) * 255}
    # the same seed draws the same jitter parameters and background, so the two jitters compare like for like
    cols["FBDA (matrix jitter)"] = FBDATransform(background=bg, seed=0)(td.clone())["pixels_aug"]
    cols["FBDA (exact HSV jitter)"] = FBDATransform(background=bg, jitter="hsv", seed=0)(td.clone())["pixels_aug"]
    cols["overlay (a=0.5)"] = RandomOverlay(background=bg, seed=0)(td.clone())["pixels_aug"]
    cols["background only"] = BackgroundReplace(background=bg, seed=0)(td.clone())["pixels_aug"]
    fig, axes = plt.subplots(args.samples, len(cols), figsize=(2 * len(cols), 2 * args.samples))
    for j, (name, x) in enumerate(cols.items()):
        for i in range(args.samples):
            ax = axes[i, j]
            ax.imshow(x[i, -3:].permute(1, 2, 0).numpy())
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(name, fontsize=9)
    fig.tight_layout()
    out = Path(args.out) / "preview.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
