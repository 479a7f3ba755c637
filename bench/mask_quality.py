"""Mask quality: mean IoU of each GMMMaskTransform mode against MuJoCo's segmentation, and ms per frame.

Random policy, standard rendering, 84x84, DMControl-GB action repeats. Each task's frames are collected once
(with the ground truth from GTMaskTransform) and then fed, in order, to one GMMMaskTransform per mode, as
one env's stream: the model is kept across episodes (``on_reset="keep"``, the default). The first
``--skip`` frames of the stream (the models' warm-up) are left out of the IoU. IoU is pooled over frames
(sum of intersections / sum of unions). ms/frame is the mask computation alone, per 84x84 frame.

    .venv/bin/python bench/mask_quality.py            # writes results/masks/quality.{md,json} and grid.png
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from torchrl_pqda.envs.dmc import make_env, pixel_physics
from torchrl_pqda.transforms.gmm_mask import GMMMaskTransform
from torchrl_pqda.transforms.gt_mask import GTMaskTransform, segmentation_mask

# the five DMControl tasks of the IoU goal, then the robot tasks (robot + peg + box are foreground)
TASKS = ["cartpole-swingup", "finger-spin", "walker-stand", "walker-walk", "cheetah-run", "robot-reach",
         "robot-peg_in_box"]
MODES = ["colour", "mog2"]


def collect(task: str, episodes: int, steps: int, seed: int) -> tuple[torch.Tensor, torch.Tensor, float]:
    """Frames ``[N, 3, 84, 84]`` and GT masks ``[N, 84, 84]`` of ``episodes`` random-policy episodes."""
    frames, gts = [], []
    for ep in range(episodes):
        env = make_env(task, seed=seed + ep, frame_stack=1, mask=GTMaskTransform())
        torch.manual_seed(seed + ep)
        td = env.rollout(steps, break_when_any_done=False)
        frames.append(torch.cat([td["pixels"][:1], td["next", "pixels"]]))
        gts.append(torch.cat([td["mask"][:1], td["next", "mask"]])[:, 0])
    physics = pixel_physics(env)
    t0 = time.perf_counter()
    for _ in range(20):
        segmentation_mask(physics, 84, 84, 0)
    gt_ms = (time.perf_counter() - t0) / 20 * 1e3
    env.close()
    return torch.cat(frames), torch.cat(gts), gt_ms


def run_mode(mode: str, frames: torch.Tensor) -> tuple[torch.Tensor, float]:
    t = GMMMaskTransform(method=mode, warmup_frames=0)
    masks, elapsed = [], 0.0
    for f in frames:
        td = TensorDict(pixels=f, batch_size=[])
        t0 = time.perf_counter()
        masks.append(t(td)["mask"][0])
        elapsed += time.perf_counter() - t0
    return torch.stack(masks), elapsed / len(frames) * 1e3


def iou(pred: torch.Tensor, gt: torch.Tensor) -> float:
    p, g = pred.bool(), gt.bool()
    return (p & g).sum().item() / max((p | g).sum().item(), 1)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--steps", type=int, default=150, help="agent steps per episode (cartpole ends at 125)")
    ap.add_argument("--skip", type=int, default=10, help="warm-up frames left out of the IoU")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("results/masks"))
    ap.add_argument("--tasks", default=",".join(TASKS), help="comma-separated tasks")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results: dict = {}
    show = []
    for i, task in enumerate(args.tasks.split(",")):
        frames, gts, gt_ms = collect(task, args.episodes, args.steps, args.seed + 100 * i)
        row = {"frames": len(frames), "gt_ms": round(gt_ms, 3)}
        masks = {}
        for mode in MODES:
            m, ms = run_mode(mode, frames)
            masks[mode] = m
            row[mode] = {"iou": round(iou(m[args.skip :], gts[args.skip :]), 3), "ms": round(ms, 3)}
        results[task] = row
        print(task, row, flush=True)
        idx = np.linspace(args.skip, len(frames) - 1, 4).astype(int)
        show.append((task, frames[idx], {k: v[idx] for k, v in masks.items()}, gts[idx]))

    cmd = "python bench/mask_quality.py " + " ".join(sys.argv[1:] if argv is None else argv)
    meta = {
        "command": cmd.strip(), "episodes": args.episodes, "steps_per_episode": args.steps,
        "warmup_frames_skipped": args.skip, "policy": "uniform random", "render_quality": "standard",
        "image_size": 84, "torch_threads": torch.get_num_threads(),
    }
    (args.out / "quality.json").write_text(json.dumps({"meta": meta, "results": results}, indent=2) + "\n")
    lines = [
        f"`{meta['command']}`", "",
        (f"Random policy, standard rendering, 84x84, {args.episodes} episodes x up to {args.steps} agent steps per "
        f"task, one model per task kept across episodes; the first {args.skip} frames (warm-up) are not scored. "
        "IoU pooled over frames against MuJoCo's segmentation (GTMaskTransform). ms = mask computation per "
        "frame on this machine (2 shared CPU cores); GT ms = one segmentation render."), "",
        "| task | frames | colour IoU | colour ms | mog2 IoU | mog2 ms | GT ms |",
        "|---|---|---|---|---|---|---|",
    ]
    for task, r in results.items():
        lines.append(
            f"| {task} | {r['frames']} | {r['colour']['iou']:.3f} | {r['colour']['ms']:.2f} | "
            f"{r['mog2']['iou']:.3f} | {r['mog2']['ms']:.2f} | {r['gt_ms']:.2f} |"
        )
    (args.out / "quality.md").write_text("\n".join(lines) + "\n")

    fig, axes = plt.subplots(4 * len(show), 4, figsize=(6, 6 * len(show)))
    for r, (task, fr, ms, gt) in enumerate(show):
        for c in range(4):
            panels = [fr[c].permute(1, 2, 0).numpy(), ms["colour"][c].numpy(), ms["mog2"][c].numpy(), gt[c].numpy()]
            for k, (img, name) in enumerate(zip(panels, ["frame", "colour", "mog2", "GT"])):
                ax = axes[4 * r + k, c]
                ax.imshow(img, cmap=None if k == 0 else "gray", vmin=0, vmax=None if k == 0 else 1)
                ax.set_xticks([]), ax.set_yticks([])
                if c == 0:
                    ax.set_ylabel(f"{task}\n{name}" if k == 0 else name, fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out / "grid.png", dpi=80)


if __name__ == "__main__":
    main()
