"""SMG's learned mask beside the GMM mask and the ground truth, on the same frames: ``results/smg/mask_preview.png``.

Usage:
    MUJOCO_GL=egl .venv/bin/python recipes/preview_smg_mask.py [--task cartpole-swingup] [--minutes 4] [--batch 8]

How the SMG model is trained here (a preview, not a training run): frames of a few random-action episodes are
rendered once (standard rendering, 84x84, frame stack 3) with MuJoCo's segmentation (the ground truth) and fed in
order to a ``GMMMaskTransform`` (the colour model, kept across episodes, as at collection). Then SMG's auxiliary
objective alone (``SMGLoss`` with ``scripts/smg.sh``'s weights: reconstruction, mask ratio 0.06, background,
inverse dynamics, foreground consistency; its attribution augmentation with the learned mask and its 1/4 - 3/4
choice with a random overlay; Adam 1e-3, gradient norm clipped at 100) trains the separated models for
``--minutes`` of wall time on batches of ``--batch`` stacks, with one thread and bf16 autocast (2x faster on this
CPU). No RL loss: the critic would also train the shared encoder, not the mask head. The mask-ratio term is on from
the first update (the reference waits 1000 updates; a preview has far fewer). Columns: the frame, SMG's soft mask
(grey, as learned), the GMM mask, the ground truth; the markdown beside the PNG gives each mask's IoU against the
ground truth over all frames (SMG's thresholded at 0.5) and the training's length and losses.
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

import torchrl_pqda  # noqa: F401 - sets MUJOCO_GL before dm_control loads
from torchrl_pqda.data.backgrounds import default_background
from torchrl_pqda.envs import make_env
from torchrl_pqda.modules import PixelEncoder
from torchrl_pqda.modules.smg import SMGModel
from torchrl_pqda.objectives import SMGLoss
from torchrl_pqda.transforms import AttributionAugmentation, RandomOverlay, RandomViewChoice
from torchrl_pqda.transforms.gmm_mask import GMMMaskTransform
from torchrl_pqda.transforms.gt_mask import GTMaskTransform

K = 3


def collect(task: str, episodes: int, steps: int, seed: int) -> dict[str, torch.Tensor]:
    """Stacks ``[N, 3k, H, W]`` at s and s', actions, and per-stack GMM and GT masks ``[N, k, H, W]``."""
    gmm = GMMMaskTransform(warmup_frames=0)
    out: dict[str, list] = {"pixels": [], "next_pixels": [], "action": [], "gmm": [], "gt": []}
    for ep in range(episodes):
        env = make_env(task, seed=seed + ep, frame_stack=1, mask=GTMaskTransform())
        torch.manual_seed(seed + ep)
        td = env.rollout(steps, break_when_any_done=False)
        env.close()
        frames = torch.cat([td["pixels"][:1], td["next", "pixels"]])  # [T + 1, 3, H, W]
        gt = torch.cat([td["mask"][:1], td["next", "mask"]])  # [T + 1, 1, H, W]
        gm = torch.stack([gmm(TensorDict(pixels=f, batch_size=[]))["mask"] for f in frames])
        # stack k frames ending at t, padding the episode start with its first frame (as CatFrames does)
        t = torch.arange(len(frames))
        idx = (t[:, None] + torch.arange(-K + 1, 1)[None]).clamp(min=0)
        pix, gts, gms = (x[idx].flatten(1, 2) for x in (frames, gt, gm))
        out["pixels"].append(pix[:-1])
        out["next_pixels"].append(pix[1:])
        out["action"].append(td["action"])
        out["gmm"].append(gms[:-1])
        out["gt"].append(gts[:-1])
    return {k: torch.cat(v) for k, v in out.items()}


def train(data: dict[str, torch.Tensor], minutes: float, batch: int, seed: int) -> tuple[SMGModel, list[dict]]:
    """SMG's auxiliary objective alone on the collected stacks for ``minutes`` of wall time."""
    torch.manual_seed(seed)
    model = SMGModel(PixelEncoder(3 * K, 84), feature_dim=50, action_dim=data["action"].shape[-1])
    loss = SMGLoss(model)  # scripts/smg.sh weights and mask ratio
    optim = torch.optim.Adam(model.parameters(), lr=1e-3, betas=(0.9, 0.999))
    images = default_background(pool_size=256, seed=seed)
    attrib = AttributionAugmentation(images, in_keys=["pixels", "smg_mask"], seed=seed + 1)
    overlay = RandomOverlay(out_keys=["pixels_overlay"], background=images, seed=seed + 2)
    choice = RandomViewChoice(["pixels_attrib", "pixels_overlay"], ["pixels_aug"], probs=[0.25, 0.75], seed=seed + 3)
    g = torch.Generator().manual_seed(seed)
    log, t0, step = [], time.perf_counter(), 0
    while time.perf_counter() - t0 < 60 * minutes:
        i = torch.randint(0, len(data["pixels"]), (batch,), generator=g)
        td = TensorDict(pixels=data["pixels"][i], action=data["action"][i],
                        next=TensorDict(pixels=data["next_pixels"][i], batch_size=[batch]), batch_size=[batch])
        with torch.no_grad():
            td["smg_mask"] = model.mask(td["pixels"])
        choice(overlay(attrib(td)))
        with torch.autocast("cpu", dtype=torch.bfloat16):
            out = loss(td)
        total = sum(v.float() for k, v in out.items() if k.startswith("loss_"))
        optim.zero_grad(set_to_none=True)
        total.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 100.0)
        optim.step()
        step += 1
        log.append({"step": step, "seconds": round(time.perf_counter() - t0, 1),
                    **{k: round(float(v.detach()), 4) for k, v in out.items()}})
    return model, log


def iou(pred: torch.Tensor, gt: torch.Tensor) -> float:
    p, g = pred.bool(), gt.bool()
    return (p & g).sum().item() / max((p | g).sum().item(), 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="cartpole-swingup")
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--steps", type=int, default=125, help="agent steps per episode (cartpole ends at 125)")
    ap.add_argument("--minutes", type=float, default=4.0, help="wall time of the SMG training")
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--skip", type=int, default=10, help="GMM warm-up frames left out of the IoU")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("results/smg"),
                    help="output folder: mask_preview.{png,md,json} go there")
    args = ap.parse_args()
    if args.out.suffix:
        ap.error(f"--out {args.out} is a folder (mask_preview.png, .md and .json go there), not a file name")
    torch.set_num_threads(1)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = collect(args.task, args.episodes, args.steps, args.seed)
    model, log = train(data, args.minutes, args.batch, args.seed)
    with torch.no_grad():
        learned = torch.cat([model.mask(x) for x in data["pixels"].split(64)])
    scored = slice(args.skip, None)
    ious = {"smg (> 0.5)": iou(learned[scored] > 0.5, data["gt"][scored]),
            "gmm": iou(data["gmm"][scored], data["gt"][scored])}
    fractions = {"smg": learned.mean().item(), "gmm": data["gmm"].float().mean().item(),
                 "gt": data["gt"].float().mean().item()}

    show = np.linspace(args.skip, len(data["pixels"]) - 1, 4).astype(int)
    cols = {"frame": data["pixels"][show, -3:].permute(0, 2, 3, 1), "SMG learned mask": learned[show, -1],
            "GMM mask": data["gmm"][show, -1], "ground truth": data["gt"][show, -1]}
    fig, axes = plt.subplots(len(show), len(cols), figsize=(2 * len(cols), 2 * len(show)))
    for j, (name, x) in enumerate(cols.items()):
        for i in range(len(show)):
            ax = axes[i, j]
            ax.imshow(x[i].numpy(), cmap=None if j == 0 else "gray", vmin=0, vmax=None if j == 0 else 1)
            ax.set_xticks([]), ax.set_yticks([])
            if i == 0:
                ax.set_title(name, fontsize=9)
    fig.suptitle(f"{args.task}: SMG after {log[-1]['step']} updates (batch {args.batch})", fontsize=9)
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out / "mask_preview.png", dpi=90)

    cmd = "MUJOCO_GL=egl python recipes/preview_smg_mask.py " + " ".join(sys.argv[1:])
    last = log[-1]
    lines = [
        f"Command: `{cmd.strip()}`", "",
        (f"{args.task}, {args.episodes} random-action episodes ({len(data['pixels'])} stacks), standard rendering. "
         f"SMG's auxiliary objective alone, {last['step']} updates of batch {args.batch} in {last['seconds']:.0f} s "
         f"(1 thread, bf16 autocast; the machine is shared, so the update count depends on its load). "
         "See the script's docstring for how it is trained."), "",
        "| mask | IoU vs ground truth | foreground fraction |", "|---|---:|---:|",
        f"| SMG learned (thresholded at 0.5) | {ious['smg (> 0.5)']:.3f} | {fractions['smg']:.3f} (soft mean) |",
        f"| GMM (colour model) | {ious['gmm']:.3f} | {fractions['gmm']:.3f} |",
        f"| ground truth | 1 | {fractions['gt']:.3f} |", "",
        (f"SMG's soft mask covers {fractions['smg']:.1%} of a frame on average, the ground truth {fractions['gt']:.1%}. "
         "Its reference trains 500k updates and adds the mask-ratio term only after the first 1000: a preview "
         "of a few CPU minutes shows the learned mask at its start, the GMM mask as it is at collection."), "",
        "Last update's terms: " + ", ".join(f"{k} {v}" for k, v in last.items() if k not in ("step", "seconds")),
    ]
    (args.out / "mask_preview.md").write_text("\n".join(lines) + "\n")
    (args.out / "mask_preview.json").write_text(json.dumps(
        {"command": cmd.strip(), "iou": ious, "fractions": fractions, "log": log}, indent=1) + "\n")
    print("\n".join(lines))
    print(f"wrote {args.out}/mask_preview.png, .md and .json")


if __name__ == "__main__":
    main()
