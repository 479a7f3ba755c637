"""The invariance probe (``torchrl_pqda/evaluation/probe.py``) of published policies or checkpoints: one table row each.

For every policy: the feature distance between the same states in the training look and in a changed view, over
the distance between two different clean states (0: the change is invisible to the encoder), and the mean
action gap, for the policy's own training augmentation, video_hard clips pasted behind the ground-truth mask
(one frame for the stack: ``still``; consecutive frames: ``moving``) and the test looks rendered from the same
seed and actions. Writes ``<out>.md`` and ``<out>.json``.

One rollout reads a video look on one clip. ``--rollouts K`` runs K rollouts on the env seeds seed + o, ...,
seed + o + K - 1, ``o`` the policy's ``eval.seed_offset`` (42 by default; a video look's clip is the env seed
modulo its clip count, so K consecutive clips, each from its own initial state) and reports each value's mean ± std
over them; the JSON keeps every rollout's values. ``--tables-from JSON`` writes an earlier run's tables again,
without policies and without probing.

    python -m bench.invariance_probe results/policies/cartpole-swingup/*.pt --out results/probe --name study
    python -m bench.invariance_probe results/policies/cartpole-swingup/*.pt --looks video_hard --rollouts 10 \\
        --out results/probe --name video_hard_10clips
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch

from bench._timing import add_output, bench_command, output_stem, write_results, write_table
from torchrl_pqda.data.dmcgb import find_root
from torchrl_pqda.evaluation import mode_env_factory
from torchrl_pqda.evaluation.aggregate import stratified_bootstrap_ci
from torchrl_pqda.evaluation.probe import make_probe
from torchrl_pqda.evaluation.sources import EvalSources
from torchrl_pqda.runner.checkpoint import load_policy
from torchrl_pqda.runner.config import preset_of


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policies", nargs="*", help="exported policies or checkpoints")
    parser.add_argument("--labels", default=None,
                        help="comma-separated names, one per policy, in place of their presets (variants of one preset)")
    parser.add_argument("--looks", default="video_hard,video_easy,color_hard", help="test looks, comma-separated")
    parser.add_argument("--steps", type=int, default=100, help="agent steps of the probe's rollout")
    parser.add_argument("--dmcgb-root", default=None, help="DMC-GB data root (default: the checkout's, if any)")
    add_output(parser, "results/probe", "probe")
    parser.add_argument("--rollouts", type=int, default=1, help="rollouts per policy, on consecutive env seeds")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--precision", default=None, choices=["fp32", "bf16", "auto"],
                        help="encoder precision (default: the policy's, resolved on this machine), as eval_cvdmc's")
    parser.add_argument("--tables-from", default=None,
                        help="an earlier run's JSON: write its tables again (no probing; the policies are not read)")
    args = parser.parse_args(argv)
    if args.rollouts < 1:
        parser.error(f"--rollouts must be >= 1, got {args.rollouts}")
    if bool(args.policies) == bool(args.tables_from):
        parser.error("give policies to probe or --tables-from JSON (an earlier run's), one of the two")
    labels = args.labels.split(",") if args.labels else None
    if labels is not None and len(labels) != len(args.policies):
        parser.error(f"--labels names {len(labels)} policies, got {len(args.policies)}")
    torch.set_num_threads(args.threads)
    if args.tables_from:
        saved = json.loads(Path(args.tables_from).read_text())
        lines = tables(saved["rows"], saved["looks"], saved["steps"], saved["rollouts"], saved["root"])
        made = [f"    {saved['command']}"] if "command" in saved else []
        lines += ["", *made, f"    {bench_command(argv)}"]
        write_table(output_stem(args), lines)  # the JSON, and the versions that made it, stay as they are
        print(f"wrote {output_stem(args).with_suffix('.md')}")
        return 0
    root = args.dmcgb_root or find_root()
    shown = root if root is None or not Path(root).is_absolute() else os.path.relpath(root, Path(__file__).parents[1])
    sources = EvalSources.from_paths(root)
    looks = [m for m in args.looks.split(",") if m]
    loaded = [load_policy(path, precision=args.precision) for path in args.policies]
    names = [(labels[i] if labels else preset_of(cfg), cfg["seed"]) for i, (_, cfg) in enumerate(loaded)]
    twice = sorted({f"{p}-s{s}" for p, s in names if names.count((p, s)) > 1})
    if twice:
        parser.error(f"several policies are {', '.join(twice)} (preset and seed): name each with --labels")
    rows = []
    for path, (policy, cfg), (preset, _) in zip(args.policies, loaded, names):
        t0 = time.perf_counter()
        run_cfg = {**cfg, "eval": {**cfg["eval"], "looks": looks, "probe_steps": args.steps,
                                   "probe_rollouts": args.rollouts}}
        probe = make_probe(run_cfg, sources, mode_env_factory(cfg["env"], sources=sources))
        rollouts = probe.per_rollout(policy)
        rows.append({"policy": path, "preset": preset, "seed": cfg["seed"], "env_seeds": probe.seeds,
                     **over_rollouts(rollouts), "rollouts": rollouts, "seconds": round(time.perf_counter() - t0, 1)})
        print(f"{path}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    command = bench_command(argv)
    lines = tables(rows, looks, args.steps, args.rollouts, str(shown)) + ["", f"    {command}"]
    write_results(output_stem(args), {"command": command, "root": str(shown), "looks": looks, "steps": args.steps,
                                      "rollouts": args.rollouts, "rows": rows}, lines)
    return 0


def tables(rows: list[dict], looks: list[str], steps: int, rollouts: int, root: str) -> list[str]:
    """Each policy's ratios and action gaps, then every two presets paired on their shared rollouts."""
    views = [k.removeprefix("ratio_") for k in rows[0] if k.startswith("ratio_") and not k.endswith("_std")]
    spread = ""
    if rollouts > 1:
        offsets = sorted({r["env_seeds"][0] - r["seed"] for r in rows})
        start = f"seed + {offsets[0]}" if len(offsets) == 1 else "the JSON's env_seeds"
        spread = f", mean ± std over {rollouts} rollouts (env seeds {start} onwards)"
    lines = [f"Invariance probe, {steps} agent steps, data root {root}: feature ratio (action gap){spread}", "",
             "| policy | " + " | ".join(views) + " |", "|---|" + "---|" * len(views)]
    for r in rows:
        cells = [cell(r, v, rollouts > 1) if f"ratio_{v}" in r else "-" for v in views]
        lines.append(f"| {r['preset']}-s{r['seed']} | " + " | ".join(cells) + " |")
    paired = paired_lines(rows, looks)
    if paired:
        said = ("Paired on the test looks: each rollout of one preset against the same seed's rollout of the other "
                "on the same env seed (the same initial state and clip; the states then follow each policy); 95 % "
                "bootstrap interval over the pooled (seed, rollout) pairs:")
        lines += ["", said, "", *paired]
    return lines


def paired_lines(rows: list[dict], looks: list[str], reps: int = 10_000) -> list[str]:
    """``a - b | value | pairs | mean difference | 95 % interval | pairs a < b | per seed`` for every two presets
    with rollouts on the same env seeds (none without such pairs).

    Examples:
        >>> rows = [{"preset": p, "seed": 0, "env_seeds": [42, 43],
        ...          "rollouts": [{"ratio_v": x, "action_gap_v": x} for x in xs]}
        ...         for p, xs in (("a", (0.5, 0.7)), ("b", (0.6, 0.6)))]
        >>> paired_lines(rows, ["v"])[2]
        '| a - b | ratio_v | 2 | +0.00 | [-0.10, +0.10] | 1 of 2 | s0 +0.00 |'
    """
    by = {(r["preset"], r["seed"]): r for r in rows}
    lines = []
    for a, b in itertools.combinations(sorted({r["preset"] for r in rows}), 2):
        both = sorted(s for p, s in by if p == a and (b, s) in by)
        seeds = [s for s in both if by[a, s]["env_seeds"] == by[b, s]["env_seeds"]]
        unpaired = "".join(f", s{s} not paired (other env seeds)" for s in both if s not in seeds)
        for key in (f"{kind}_{look}" for look in looks for kind in ("ratio", "action_gap")):
            diffs = {s: [x[key] - y[key] for x, y in zip(by[a, s]["rollouts"], by[b, s]["rollouts"])] for s in seeds
                     if key in by[a, s]["rollouts"][0]}
            flat = np.array([d for s in diffs for d in diffs[s]])
            if flat.size == 0:
                continue
            low, high = stratified_bootstrap_ci(flat, np.mean, reps=reps)
            per_seed = ", ".join(f"s{s} {np.mean(v):+.2f}" for s, v in diffs.items())
            lines.append(f"| {a} - {b} | {key} | {flat.size} | {flat.mean():+.2f} | [{low:+.2f}, {high:+.2f}] | "
                         f"{int((flat < 0).sum())} of {flat.size} | {per_seed}{unpaired} |")
    head = ["| a - b | value | pairs | mean difference | 95 % interval | pairs a < b (a more invariant) | per seed |",
            "|---|---|---:|---:|---|---:|---|"]
    return head + lines if lines else []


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
