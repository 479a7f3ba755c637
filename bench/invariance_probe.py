"""The invariance probe (``torchrl_pqda/evaluation/probe.py``) of published policies or checkpoints: one table row each.

For every policy: the feature distance between the same states in the training look and in a changed view, over
the distance between two different clean states (0: the change is invisible to the encoder), and the mean
action gap, for the policy's own training augmentation, video_hard clips pasted behind the ground-truth mask
(one frame for the stack: ``still``; consecutive frames: ``moving``) and the test looks rendered from the same
seed and actions. Writes ``<out>.md`` and ``<out>.json``.

One rollout reads a video look on one clip. ``--rollouts K`` runs K rollouts on the env seeds seed + 42, ...,
seed + 42 + K - 1 (a video look's clip is the env seed modulo its clip count, so K consecutive clips, each from
its own initial state) and reports each value's mean ± std over them; the JSON keeps every rollout's values.

    python -m bench.invariance_probe results/policies/cartpole-swingup/*.pt --out results/probe --name study
    python -m bench.invariance_probe results/policies/cartpole-swingup/*.pt --looks video_hard --rollouts 10 \
        --out results/probe --name video_hard_10clips
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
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
    parser.add_argument("--rollouts", type=int, default=1, help="rollouts per policy, on consecutive env seeds")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args(argv)
    if args.rollouts < 1:
        parser.error(f"--rollouts must be >= 1, got {args.rollouts}")
    torch.set_num_threads(args.threads)
    root = args.dmcgb_root or find_root()
    shown = root if root is None or not Path(root).is_absolute() else os.path.relpath(root, Path(__file__).parents[1])
    sources = EvalSources.from_paths(root)
    looks = [m for m in args.looks.split(",") if m]
    rows = []
    for path in args.policies:
        t0 = time.perf_counter()
        policy, cfg = load_policy(path)
        env_seeds, rollouts = [], []
        for k in range(args.rollouts):
            offset = int(cfg["eval"]["seed_offset"]) + k
            run_cfg = {**cfg, "eval": {**cfg["eval"], "looks": looks, "probe_steps": args.steps, "seed_offset": offset}}
            probe = make_probe(run_cfg, sources, mode_env_factory(cfg["env"], sources=sources))
            env_seeds.append(probe.seed)
            rollouts.append(probe(policy))
        rows.append({"policy": path, "preset": preset_of(cfg), "seed": cfg["seed"], "env_seeds": env_seeds,
                     **over_rollouts(rollouts), "rollouts": rollouts, "seconds": round(time.perf_counter() - t0, 1)})
        print(f"{path}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    views = [k.removeprefix("ratio_") for k in rows[0] if k.startswith("ratio_") and not k.endswith("_std")]
    header = "| policy | " + " | ".join(views) + " |"
    spread = f", mean ± std over {args.rollouts} rollouts (env seeds seed + 42 onwards)" if args.rollouts > 1 else ""
    lines = [f"Invariance probe, {args.steps} agent steps, data root {shown}: feature ratio (action gap){spread}", "",
             header, "|---|" + "---|" * len(views)]
    for r in rows:
        cells = [cell(r, v, args.rollouts > 1) if f"ratio_{v}" in r else "-" for v in views]
        lines.append(f"| {r['preset']}-s{r['seed']} | " + " | ".join(cells) + " |")
    lines += ["", f"    {bench_command(argv)}"]
    write_results(output_stem(args), {"root": str(shown), "looks": looks, "steps": args.steps,
                                      "rollouts": args.rollouts, "rows": rows}, lines)
    return 0


def over_rollouts(rollouts: list[dict[str, float]]) -> dict[str, float]:
    """Each value's mean over the rollouts, and its std under ``<key>_std``.

    Examples:
        >>> over_rollouts([{"ratio_own": 0.2}, {"ratio_own": 0.4}])
        {'ratio_own': 0.3, 'ratio_own_std': 0.1}
    """
    out = {}
    for key in rollouts[0]:
        values = np.array([r[key] for r in rollouts])
        out[key], out[f"{key}_std"] = round(float(values.mean()), 6), round(float(values.std()), 6)
    return out


def cell(row: dict, view: str, spread: bool) -> str:
    """``ratio (action gap)``, with the ratio's std over rollouts when ``spread``."""
    ratio = f"{row[f'ratio_{view}']:.2f}" + (f" ± {row[f'ratio_{view}_std']:.2f}" if spread else "")
    return f"{ratio} ({row[f'action_gap_{view}']:.2f})"


if __name__ == "__main__":
    raise SystemExit(main())
