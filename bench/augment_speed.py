"""Time each sampling-time augmentation on a batch of 128 stacked 84x84 frames against one pixel SAC update.

Usage:
    .venv/bin/python -m bench.augment_speed [--batch 128] [--reps 10] [--out results/bench]

Both are measured in the same run, round-robin (one update, then each transform once, per round), so that the
machine's load drifts hit them alike. The update is ``PixelSAC.update`` (pixel SAC, no augmentation). Writes
``<out>.md`` and ``<out>.json``.
"""

from __future__ import annotations

import argparse

import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from bench._timing import add_output, bench_command, output_stem, time_round_robin, write_results
from torchrl_pqda.agents import PixelSAC
from torchrl_pqda.data.backgrounds import VideoFolderBackground, default_background
from torchrl_pqda.data.dmcgb import find_root
from torchrl_pqda.transforms.fbda import FBDATransform
from torchrl_pqda.transforms.fbda_ablations import BackgroundReplace, ForegroundJitter
from torchrl_pqda.transforms.random_conv import RandomConv
from torchrl_pqda.transforms.random_overlay import RandomOverlay
from torchrl_pqda.transforms.random_shift import RandomShift


def _batch(b: int, action_dim: int = 6) -> TensorDict:
    g = torch.Generator().manual_seed(0)
    mask = torch.zeros(b, 3, 84, 84, dtype=torch.uint8)
    mask[:, :, 20:64, 30:54] = 1
    return TensorDict(
        pixels=torch.randint(0, 256, (b, 9, 84, 84), dtype=torch.uint8, generator=g),
        mask=mask,
        action=torch.rand(b, action_dim, generator=g) * 2 - 1,
        next=TensorDict(
            pixels=torch.randint(0, 256, (b, 9, 84, 84), dtype=torch.uint8, generator=g),
            reward=torch.rand(b, 1, generator=g),
            done=torch.zeros(b, 1, dtype=torch.bool),
            terminated=torch.zeros(b, 1, dtype=torch.bool),
            batch_size=[b],
        ),
        batch_size=[b],
    )


def _update_fn(batch: TensorDict):
    """The pixel SAC update (consistency none) on the clean batch: the baseline the transforms are compared to."""
    agent = PixelSAC(Bounded(-1, 1, shape=(batch["action"].shape[-1],)), in_channels=9, image_size=84)
    clean = batch.exclude("mask")
    return lambda: agent.update(clean.clone())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--reps", type=int, default=10)
    add_output(parser, "results/bench", "augment_speed")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    command = bench_command()

    batch = _batch(args.batch)
    bg = default_background(pool_size=1024, size=84)
    transforms = {
        "RandomShift(pixels+mask)": RandomShift(in_keys=["pixels", "mask"], seed=0),
        "FBDA (matrix jitter, image bg)": FBDATransform(background=bg, seed=0),
        "FBDA (matrix jitter, image bg, motion=per_frame)": FBDATransform(background=bg, motion="per_frame", seed=0),
        "FBDA (matrix jitter, image bg, motion=pan)": FBDATransform(background=bg, motion="pan", seed=0),
        "FBDA (exact HSV jitter, image bg)": FBDATransform(background=bg, jitter="hsv", seed=0),
        "ForegroundJitter (matrix)": ForegroundJitter(seed=0),
        "BackgroundReplace (image bg)": BackgroundReplace(background=bg, seed=0),
        "RandomOverlay (a=0.5)": RandomOverlay(background=bg, seed=0),
        "RandomOverlay (a=0.5, motion=per_frame)": RandomOverlay(background=bg, motion="per_frame", seed=0),
        "RandomConv": RandomConv(seed=0),
    }
    dmcgb = find_root()  # optional: only for the video-background row ($PQDA_DMCGB_ROOT or beside the repo)
    if dmcgb is not None:
        transforms["FBDA (matrix jitter, video bg, motion=video)"] = FBDATransform(
            background=VideoFolderBackground(dmcgb / "video_hard", size=84, max_frames=100), seed=0
        )
    update = _update_fn(batch)
    td = batch.select("pixels", "mask")
    fns = {"update": update, **{name: (lambda t=t: t(td.clone(False))) for name, t in transforms.items()
                                if "HSV" not in name}}
    t = time_round_robin(fns, rounds=args.reps)
    # the exact HSV jitter is ~30x slower: a few rounds of it beside the update
    hsv = {n: (lambda t=tr: t(td.clone(False))) for n, tr in transforms.items() if "HSV" in n}
    t_hsv = time_round_robin({"update": update, **hsv}, rounds=2)  # ~30x slower: fewer rounds, own baseline
    rows = [{"transform": name, "ms": src[name] * 1e3, "ratio_to_update": src[name] / src["update"]}
            for name in transforms for src in [t_hsv if name in hsv else t]]
    result = {
        "command": command,
        "batch": args.batch,
        "shape": [args.batch, 9, 84, 84],
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "update": "PixelSAC.update, consistency=none",
        "update_ms": t["update"] * 1e3,
        "rows": rows,
    }
    lines = [
        f"`{command}`",
        "",
        (f"Batch {args.batch} x 9 x 84 x 84 uint8, CPU, torch {torch.__version__}, {torch.get_num_threads()} threads. "
         f"Each round times one pixel SAC update (PixelSAC.update, no augmentation) and each transform once; "
         f"medians of {args.reps} rounds (the exact HSV jitter: 2). Update: {t['update'] * 1e3:.0f} ms."),
        "",
        "| transform | ms / batch | % of one SAC update |",
        "|---|---:|---:|",
        *(f"| {r['transform']} | {r['ms']:.1f} | {100 * r['ratio_to_update']:.1f}% |" for r in rows),
    ]
    write_results(output_stem(args), result, lines)


if __name__ == "__main__":
    main()
