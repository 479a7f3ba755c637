"""The agent's share of the frame per task, from MuJoCo's segmentation: SMG's mask-ratio prior where its scripts
give none.

SMG pulls its learned mask's mean towards ``--mask_percentage`` (0.06 in ``scripts/smg.sh``, for walker-walk, its
only script). For the other tasks this measures the ground-truth foreground fraction: ``--seeds`` episodes of
``--steps`` uniformly random agent steps each, at 84x84, the benchmark's rendering (``render_quality=standard``).
Writes ``<out>.md`` and ``<out>.json``.

    python -m bench.gt_mask_fraction --steps 100 --seeds 2
"""

from __future__ import annotations

import argparse

import torch

from bench._timing import add_output, bench_command, output_stem, write_results
from torchrl_pqda.envs import make_env
from torchrl_pqda.envs.tasks import TASKS
from torchrl_pqda.transforms import GTMaskTransform


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--tasks", default=",".join(sorted(TASKS)))
    add_output(p, "results/methods", "gt_mask_fraction")
    args = p.parse_args()
    torch.set_num_threads(1)
    rows = []
    for task in args.tasks.split(","):
        torch.manual_seed(0)
        fractions = []
        for seed in range(args.seeds):
            env = make_env(task, seed, frame_stack=1, render_quality="standard", mask=GTMaskTransform)
            fractions.append(env.rollout(args.steps)["next", "mask"].float().mean().item())
            env.close()
        rows.append({"task": task, "fraction": sum(fractions) / len(fractions), "per_seed": fractions})
    command = bench_command()
    setting = (f"Ground-truth foreground fraction, {args.seeds} episodes x {args.steps} random agent steps, 84x84, "
               "standard rendering.")
    lines = [f"`{command}`", "", setting, "", "| task | fraction | per episode |", "|---|---:|---|",
             *(f"| {r['task']} | {r['fraction']:.4f} | {', '.join(f'{f:.4f}' for f in r['per_seed'])} |" for r in rows)]
    write_results(output_stem(args), {"command": command, "rows": rows}, lines)


if __name__ == "__main__":
    main()
