"""Which colours ``colour_change`` misses: per colour bin, the agent pixels it leaves out and why.

For one setting and task of ``bench/mask_quality.py`` (the same streams: ``--frames`` reads the recorded ones), the
default ``ColourChangeModel`` sees each seed's stream in order; over the scored frames (the first ``--skip`` of each
stream left out) every agent pixel (``GTMaskTransform``) the mask misses is counted against its colour bin. For the
bins that cost the most IoU: their mean colour, the share of the agent's pixels they hold, the mask's recall on
them, the share of the bin's pixels that are agent, and the bin's change rate (changed / seen, the model's own
statistic at the end of the stream, mean over seeds). A bin that is nearly all agent but has a low change rate is
an agent part the motion cue cannot see (a part that never moves).

    python -m bench.mask_misses --frames runs/mask_frames --setting dmcgb --task finger-spin
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bench._timing import bench_command, write_results
from bench.mask_quality import SETTINGS, stream, stream_seed
from torchrl_pqda.transforms.mask_models import ColourChangeModel


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--setting", default="dmcgb", choices=list(SETTINGS))
    ap.add_argument("--task", default="finger-spin")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--episodes", type=int, default=3, help="episodes per seed (DMC settings)")
    ap.add_argument("--steps", type=int, default=100, help="agent steps per episode at most (DMC settings)")
    ap.add_argument("--robot-episodes", type=int, default=6)
    ap.add_argument("--skip", type=int, default=10)
    ap.add_argument("--top", type=int, default=5, help="bins listed")
    ap.add_argument("--frames", type=Path, default=None, help="folder of recorded streams (bench/mask_quality.py)")
    ap.add_argument("--out", type=Path, default=Path("results/masks"))
    args = ap.parse_args(argv)
    tasks, action_repeat, what = SETTINGS[args.setting]
    if args.task not in tasks:
        raise SystemExit(f"task {args.task!r} is not in setting {args.setting!r}: {tasks}")
    i = tasks.index(args.task)
    episodes, steps = (args.robot_episodes, 50) if args.setting == "robot" else (args.episodes, args.steps)
    n = ColourChangeModel()._counts.shape[0]
    agent, missed, seen, colour = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, 3))
    rates, union = [], 0
    for s in range(args.seeds):
        seed = stream_seed(s, i)
        frames, gts, _, _ = stream(args.frames, args.setting, args.task, seed, episodes, steps, action_repeat)
        model = ColourChangeModel()
        for k, (frame, gt) in enumerate(zip(frames.permute(0, 2, 3, 1).numpy(), gts.numpy().astype(bool))):
            frame = np.ascontiguousarray(frame)
            mask = model.apply(frame).astype(bool)
            if k < args.skip:
                continue
            bins = model._bins(frame)
            miss = gt & ~mask
            agent += np.bincount(bins[gt], minlength=n)
            missed += np.bincount(bins[miss], minlength=n)
            seen += np.bincount(bins.ravel(), minlength=n)
            np.add.at(colour, bins[miss], frame[miss])
            union += int((gt | mask).sum())
        counts = model._counts
        rates.append(counts[:, 1] / np.maximum(counts[:, 0], 1))
    rate = np.mean(rates, 0)
    order = np.argsort(-missed)[: args.top]
    rows = []
    for b in order:
        rows.append({
            "bin": int(b), "mean_missed_rgb": [int(v) for v in colour[b] / max(missed[b], 1)],
            "iou_cost": round(missed[b] / union, 4), "share_of_agent": round(agent[b] / agent.sum(), 4),
            "recall": round(1 - missed[b] / max(agent[b], 1), 3), "agent_share_of_bin": round(agent[b] / seen[b], 3),
            "change_rate": round(float(rate[b]), 4),
        })
    command = bench_command(argv)
    lines = [f"`{command}`", "",
             (f"{args.task}, {what}, {args.seeds} seeds: the colour bins whose agent pixels `colour_change` misses "
             f"most (pooled over seeds and scored frames; all missed agent pixels cost "
             f"{missed.sum() / union:.3f} IoU of the union)."), "",
             "| bin | mean missed RGB | IoU cost | share of agent px | recall | agent share of bin | change rate |",
             "|---:|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['bin']} | {tuple(r['mean_missed_rgb'])} | {r['iou_cost']:.3f} | {r['share_of_agent']:.3f} "
                     f"| {r['recall']:.2f} | {r['agent_share_of_bin']:.2f} | {r['change_rate']:.3f} |")
    result = {"command": command, "missed_iou_cost": round(missed.sum() / union, 4), "bins": rows}
    write_results(args.out / f"misses_{args.setting}_{args.task}", result, lines)


if __name__ == "__main__":
    main()
