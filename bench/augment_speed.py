"""Time each sampling-time augmentation on a batch of 128 stacked 84x84 frames against one pixel SAC update.

Usage:
    .venv/bin/python bench/augment_speed.py [--batch 128] [--reps 10] [--out results/augment/speed]

Both are measured in the same run (same machine load). The update is the real ``PixelSAC.update`` from
``torchrl_pqda.modules`` when importable, else a stand-in of the same size (4-layer conv encoder, 32 filters,
first stride 2 -> linear 50 -> LayerNorm -> tanh, forward + backward, two 1024-1024 MLP heads). Writes
``<out>.md`` and ``<out>.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import torch
from tensordict import TensorDict

from torchrl_pqda.data.backgrounds import VideoFolderBackground, default_background
from torchrl_pqda.transforms.baselines import BackgroundReplace, ForegroundJitter, RandomConv, RandomOverlay
from torchrl_pqda.transforms.fbda import FBDATransform
from torchrl_pqda.transforms.random_shift import RandomShift

DMCGB = Path("/work/shared/data/dmcgb/video_hard")  # optional: only for the video-background row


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


def _time(fn, reps: int, warmup: int = 2) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def _update_fn(batch: TensorDict):
    """The real pixel SAC update if the agent module is importable, else the stand-in; returns (fn, label)."""
    try:
        from torchrl.data import Bounded

        from torchrl_pqda.modules.agent import PixelSAC

        agent = PixelSAC(Bounded(-1, 1, shape=(batch["action"].shape[-1],)), in_channels=9, image_size=84)
        clean = batch.exclude("mask")
        return (lambda: agent.update(clean.clone())), "PixelSAC.update (torchrl_pqda.modules.agent, consistency=none)"
    except Exception as err:  # noqa: BLE001 - any import/build failure: fall back to the stand-in
        print(f"real update unavailable ({type(err).__name__}: {err}); using the stand-in", file=sys.stderr)
    from torch import nn

    enc = nn.Sequential(
        nn.Conv2d(9, 32, 3, stride=2), nn.ReLU(), nn.Conv2d(32, 32, 3), nn.ReLU(),
        nn.Conv2d(32, 32, 3), nn.ReLU(), nn.Conv2d(32, 32, 3), nn.ReLU(), nn.Flatten(),
        nn.LazyLinear(50), nn.LayerNorm(50), nn.Tanh(),
    )
    a = batch["action"].shape[-1]
    heads = nn.ModuleList(
        nn.Sequential(nn.Linear(50 + a, 1024), nn.ReLU(), nn.Linear(1024, 1024), nn.ReLU(), nn.Linear(1024, 1))
        for _ in range(2)
    )
    enc(batch["pixels"][:1].float())
    opt = torch.optim.Adam([*enc.parameters(), *heads.parameters()], lr=1e-3)

    def step():
        z = enc(batch["pixels"].float() / 255)
        za = torch.cat([z, batch["action"]], -1)
        loss = sum(h(za).pow(2).mean() for h in heads)
        opt.zero_grad()
        loss.backward()
        opt.step()

    return step, "stand-in (4x conv3x3-32, linear 50, LayerNorm, tanh; two 1024-1024 heads; fwd+bwd+Adam)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--reps", type=int, default=10)
    parser.add_argument("--out", default="results/augment/speed")
    args = parser.parse_args()
    command = "python " + " ".join(sys.argv)

    batch = _batch(args.batch)
    bg = default_background(pool_size=1024, size=84)
    transforms = {
        "RandomShift(pixels+mask)": RandomShift(in_keys=["pixels", "mask"], seed=0),
        "FBDA (matrix jitter, image bg)": FBDATransform(background=bg, seed=0),
        "FBDA (exact HSV jitter, image bg)": FBDATransform(background=bg, jitter="hsv", seed=0),
        "ForegroundJitter (matrix)": ForegroundJitter(seed=0),
        "BackgroundReplace (image bg)": BackgroundReplace(background=bg, seed=0),
        "RandomOverlay (a=0.5)": RandomOverlay(background=bg, seed=0),
        "RandomConv": RandomConv(seed=0),
    }
    if DMCGB.is_dir():
        transforms["FBDA (matrix jitter, video bg)"] = FBDATransform(
            background=VideoFolderBackground(DMCGB, size=84, max_frames=100), seed=0
        )
    update, update_label = _update_fn(batch)
    t_update = _time(update, reps=max(3, args.reps // 2))
    rows = []
    for name, t in transforms.items():
        td = batch.select("pixels", "mask")
        reps = 3 if "HSV" in name else args.reps
        sec = _time(lambda t=t, td=td: t(td.clone(False)), reps=reps)
        rows.append({"transform": name, "ms": sec * 1e3, "ratio_to_update": sec / t_update})
    t_update2 = _time(update, reps=max(3, args.reps // 2))  # again after: the machine's load drifts
    result = {
        "command": command,
        "batch": args.batch,
        "shape": [args.batch, 9, 84, 84],
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "update": update_label,
        "update_ms_before": t_update * 1e3,
        "update_ms_after": t_update2 * 1e3,
        "rows": rows,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(result, indent=2))
    lines = [
        f"`{command}`",
        "",
        (f"Batch {args.batch} x 9 x 84 x 84 uint8, CPU, torch {torch.__version__}, {torch.get_num_threads()} threads, "
        f"median of repeats. Update: {update_label}: {t_update * 1e3:.0f} ms before the transforms, "
        f"{t_update2 * 1e3:.0f} ms after; ratios use the first."),
        "",
        "| transform | ms / batch | % of one SAC update |",
        "|---|---:|---:|",
        *(f"| {r['transform']} | {r['ms']:.1f} | {100 * r['ratio_to_update']:.1f}% |" for r in rows),
    ]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
