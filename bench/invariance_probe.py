"""The invariance probe (``torchrl_pqda/evaluation/probe.py``) of published policies or checkpoints: one table row each.

For every policy: the feature distance between the same states in the training look and in a changed view, over
the distance between two different clean states (0: the change is invisible to the encoder), and the mean
action gap, for the policy's own training augmentation, video_hard clips pasted behind the ground-truth mask
(one frame for the stack: ``still``; consecutive frames: ``moving``) and the test looks rendered from the same
seed and actions. Writes ``<out>.md`` and ``<out>.json``.

    python -m bench.invariance_probe results/policies/cartpole-swingup/*.pt --out results/probe --name study
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import torch

from bench._timing import add_output, bench_command, output_stem, write_results
from torchrl_pqda.data.dmcgb import find_root
from torchrl_pqda.evaluation import mode_env_factory
from torchrl_pqda.evaluation.probe import make_probe
from torchrl_pqda.evaluation.sources import EvalSources
from torchrl_pqda.runner.checkpoint import load_policy
from torchrl_pqda.runner.config import preset_of


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policies", nargs="+", help="exported policies or checkpoints")
    parser.add_argument("--looks", default="video_hard,video_easy,color_hard", help="test looks, comma-separated")
    parser.add_argument("--steps", type=int, default=100, help="agent steps of the probe's rollout")
    parser.add_argument("--dmcgb-root", default=None, help="DMC-GB data root (default: the checkout's, if any)")
    add_output(parser, "results/probe", "probe")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    root = args.dmcgb_root or find_root()
    shown = root if root is None or not Path(root).is_absolute() else os.path.relpath(root, Path(__file__).parents[1])
    sources = EvalSources.from_paths(root)
    looks = [m for m in args.looks.split(",") if m]
    rows = []
    for path in args.policies:
        t0 = time.perf_counter()
        policy, cfg = load_policy(path)
        cfg = {**cfg, "eval": {**cfg["eval"], "looks": looks, "probe_steps": args.steps}}
        probe = make_probe(cfg, sources, mode_env_factory(cfg["env"], sources=sources))
        rows.append({"policy": path, "preset": preset_of(cfg), "seed": cfg["seed"], **probe(policy),
                     "seconds": round(time.perf_counter() - t0, 1)})
        print(f"{path}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    views = [k.removeprefix("ratio_") for k in rows[0] if k.startswith("ratio_")]
    header = "| policy | " + " | ".join(views) + " |"
    lines = [f"Invariance probe, {args.steps} agent steps, data root {shown}: feature ratio (action gap)", "",
             header, "|---|" + "---|" * len(views)]
    for r in rows:
        cells = [f"{r[f'ratio_{v}']:.2f} ({r[f'action_gap_{v}']:.2f})" if f"ratio_{v}" in r else "-" for v in views]
        lines.append(f"| {r['preset']}-s{r['seed']} | " + " | ".join(cells) + " |")
    lines += ["", f"    {bench_command(argv)}"]
    write_results(output_stem(args), {"root": str(shown), "looks": looks, "steps": args.steps, "rows": rows}, lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
