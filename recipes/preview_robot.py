"""Preview of the robot tasks' six looks (train, test1..test5): a PNG grid, one row per task, at 84x84.

Each row shows the same seeded state in every look (the looks recolour skybox, floor and table only), plus the
ground-truth mask (robot, peg, box, target) in the last column.

Usage:
    python recipes/preview_robot.py                       # writes results/robot/preview.png
    python recipes/preview_robot.py --size 168 --steps 5 --out /tmp/robot
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from torchrl_pqda.envs import make_env
from torchrl_pqda.envs.robot import LOOK_COLORS
from torchrl_pqda.envs.tasks import ROBOT_TASKS
from torchrl_pqda.transforms.gt_mask import GTMaskTransform


def frame_for(task: str, look: str, seed: int, steps: int, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The frame (uint8 HWC) and GT mask after ``steps`` fixed-action steps of ``task`` in ``look``."""
    env = make_env(task, seed=seed, look=look, frame_stack=1, image_size=size, mask=GTMaskTransform())
    td = env.reset()
    for _ in range(steps):
        # a fixed push down and to the right so the arm leaves its start pose the same way in every look
        td["action"] = torch.tensor([0.5, -0.3, -0.6], dtype=env.action_spec.dtype)
        td = env.step(td)["next"]
    env.close()
    return td["pixels"][-3:].permute(1, 2, 0).numpy(), td["mask"][-1].numpy()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default=",".join(ROBOT_TASKS), help="comma-separated robot tasks (rows)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=3, help="agent steps before the frame is taken")
    p.add_argument("--size", type=int, default=84, help="rendered frame size (the agent sees 84)")
    p.add_argument("--out", default="results/robot", help="folder: the picture is <out>/preview.png")
    args = p.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = [t for t in args.tasks.split(",") if t]
    cols = [*LOOK_COLORS, "GT mask"]
    fig, axes = plt.subplots(len(tasks), len(cols), figsize=(1.6 * len(cols), 1.8 * len(tasks)), squeeze=False)
    for i, task in enumerate(tasks):
        for j, look in enumerate(LOOK_COLORS):
            frame, mask = frame_for(task, look, args.seed, args.steps, args.size)
            axes[i, j].imshow(frame)
            if i == 0:
                axes[i, j].set_title(f"{look}\n{LOOK_COLORS[look]}", fontsize=7)
        axes[i, -1].imshow(mask, cmap="gray", vmin=0, vmax=1)
        if i == 0:
            axes[i, -1].set_title("GT mask\n(every look)", fontsize=7)
        axes[i, 0].set_ylabel(task, fontsize=7)
        for ax in axes[i]:
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    out = Path(args.out) / "preview.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
