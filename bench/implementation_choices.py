"""The measurements behind two implementation choices the code's docstrings point to, as ratios in one run.

1. ``PixelSAC.encode`` runs the encoder once per view (two calls of B frames) rather than once on the
   concatenated views (one call of 2B): forward + backward of :class:`~torchrl_pqda.modules.PixelEncoder`.
2. ``fbda.masked_select`` selects uint8 foreground/background pixels with bitwise ops rather than ``torch.where``.

Each is timed with glibc's default allocator settings and with ``MALLOC_MMAP_THRESHOLD_=4000000000`` (what the
Makefile exports): the script runs itself once per setting, one torch thread, round-robin medians.

    python -m bench.implementation_choices [--batch 128] [--rounds 5] [--out results/bench]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import torch

from bench._timing import bench_command, time_round_robin
from torchrl_pqda.modules import PixelEncoder
from torchrl_pqda.transforms.fbda import masked_select

SETTINGS = {"glibc default": None, "MALLOC_MMAP_THRESHOLD_=4000000000": "4000000000"}


def measure(batch: int, rounds: int) -> dict[str, float]:
    torch.set_num_threads(1)
    torch.manual_seed(0)
    enc = PixelEncoder(9, 84)
    views = [torch.randint(0, 256, (batch, 9, 84, 84), dtype=torch.uint8) for _ in range(2)]

    def per_view():
        sum(enc(v).sum() for v in views).backward()

    def concatenated():
        enc(torch.cat(views)).sum().backward()

    fg, bg = (torch.randint(0, 256, (batch, 3, 3, 84, 84), dtype=torch.uint8) for _ in range(2))
    mask = torch.rand(batch, 3, 1, 84, 84) < 0.3
    fns = {
        "encode: two calls of B": per_view,
        "encode: one call of 2B": concatenated,
        "select: torch.where": lambda: torch.where(mask, fg, bg),
        "select: bitwise (masked_select)": lambda: masked_select(mask, fg, bg),
    }
    assert torch.equal(fns["select: torch.where"](), fns["select: bitwise (masked_select)"]())
    return time_round_robin(fns, rounds)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--out", default="results/bench")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        print(json.dumps(measure(args.batch, args.rounds)))
        return
    seconds = {}
    for name, value in SETTINGS.items():
        env = {k: v for k, v in os.environ.items() if k != "MALLOC_MMAP_THRESHOLD_"}
        if value is not None:
            env["MALLOC_MMAP_THRESHOLD_"] = value
        cmd = [sys.executable, "-m", "bench.implementation_choices", "--child", "--batch", str(args.batch),
               "--rounds", str(args.rounds)]
        seconds[name] = json.loads(subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
                                   .stdout.strip().splitlines()[-1])
    ratios = {
        name: {
            "one call of 2B / two calls of B": t["encode: one call of 2B"] / t["encode: two calls of B"],
            "torch.where / bitwise select": t["select: torch.where"] / t["select: bitwise (masked_select)"],
        }
        for name, t in seconds.items()
    }
    cmd = bench_command()
    lines = [f"Command: `{cmd}`", "",
             (f"torch {torch.__version__}, 1 thread, batch {args.batch} (encoder: 9 x 84 x 84 uint8 frames, "
              f"forward + backward; select: [{args.batch}, 3, 3, 84, 84] uint8), median of {args.rounds} "
              "round-robin rounds per allocator setting. The machine is shared: absolute times are noise, the "
              "ratios within one setting are the result."), "",
             "| allocator | " + " | ".join(next(iter(seconds.values()))) + " |",
             "|---|" + "---:|" * len(next(iter(seconds.values())))]
    lines += [f"| {name} | " + " | ".join(f"{v:.4f} s" for v in t.values()) + " |" for name, t in seconds.items()]
    lines += ["", "| allocator | " + " | ".join(next(iter(ratios.values()))) + " |", "|---|---:|---:|"]
    lines += [f"| {name} | " + " | ".join(f"{v:.2f}" for v in r.values()) + " |" for name, r in ratios.items()]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "implementation_choices.md").write_text("\n".join(lines) + "\n")
    (out / "implementation_choices.json").write_text(json.dumps({"command": cmd, "seconds": seconds,
                                                                 "ratios": ratios}, indent=2))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
