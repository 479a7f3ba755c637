"""Preview of the benchmark modes: a PNG grid of one frame per mode and task (like the paper's Figure 2).

Usage:
    python recipes/preview_modes.py --tasks walker-walk,cartpole-swingup --out results/envs
    python recipes/preview_modes.py --dmcgb-root ../shared/data/dmcgb --steps 10
    python recipes/preview_modes.py --looks train,distracting_cs --tasks walker-walk,cartpole-swingup,finger-spin \\
        --name preview_distracting_cs  # DMC-GB's 8 intensities (--distracting-cs-dir: DAVIS's JPEGImages/480p)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from torchrl_pqda.envs import LOOKS, make_env
from torchrl_pqda.envs.look_plugins import load_look_modules
from torchrl_pqda.envs.looks import MODES, modes_from_arg
from torchrl_pqda.evaluation.sources import EvalSources


def frame_for(task: str, mode: str, seed: int, steps: int, size: int, sources: EvalSources) -> np.ndarray:
    """The last frame (uint8 HWC) after ``steps`` zero-action steps of ``task`` in ``mode``."""
    look = sources.look(mode) if mode in LOOKS else mode
    env = make_env(task, seed=seed, look=look, frame_stack=1, image_size=size)
    td = env.reset()
    for _ in range(steps):
        td["action"] = torch.zeros(env.action_spec.shape)
        td = env.step(td)["next"]
    env.close()
    return td["pixels"][-3:].permute(1, 2, 0).numpy()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="walker-walk,cartpole-swingup", help="comma-separated tasks (rows)")
    p.add_argument("--looks", default="all",
                   help=f"comma-separated looks or groups (dmcgb, cvdmc, distracting_cs, all): {MODES}")
    p.add_argument("--look-module", action="append", default=[],
                   help="a look file or module to import first, which registers looks of its own (repeatable)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--steps", type=int, default=5, help="agent steps before the frame is taken")
    p.add_argument("--size", type=int, default=84, help="rendered frame size")
    p.add_argument("--dmcgb-root", default=None, help="DMC-GB data root (default: held-out photo crops, noise model)")
    p.add_argument("--video-easy-dir", default=None, help="clip folder of video_easy (overrides the root's)")
    p.add_argument("--video-hard-dir", default=None, help="clip folder of video_hard (overrides the root's)")
    p.add_argument("--distracting-cs-dir", default=None,
                    help="clip folder of the distracting_cs backgrounds (DAVIS 2017's JPEGImages/480p)")
    p.add_argument("--color-dir", default=None, help="folder with DMC-GB's color_easy.pt / color_hard.pt")
    p.add_argument("--out", default="results/envs", help="folder: the picture is <out>/<name>.png")
    p.add_argument("--name", default="preview_modes", help="the picture's file stem")
    args = p.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sources = EvalSources.from_paths(args.dmcgb_root, video_easy_dir=args.video_easy_dir,
                                     video_hard_dir=args.video_hard_dir, color_dir=args.color_dir,
                                     distracting_cs_dir=args.distracting_cs_dir)
    tasks = [t for t in args.tasks.split(",") if t]
    load_look_modules(args.look_module)
    modes = modes_from_arg(args.looks)
    fig, axes = plt.subplots(len(tasks), len(modes), figsize=(1.6 * len(modes), 1.8 * len(tasks)), squeeze=False)
    for i, task in enumerate(tasks):
        for j, mode in enumerate(modes):
            ax = axes[i, j]
            ax.imshow(frame_for(task, mode, args.seed, args.steps, args.size, sources))
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(mode.replace("cvdmc_", "cvdmc\n").replace("_video", "\nvideo"), fontsize=7)
            if j == 0:
                ax.set_ylabel(task, fontsize=7)
    fig.tight_layout()
    out = Path(args.out) / f"{args.name}.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
