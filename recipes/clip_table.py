"""A video mode's returns clip by clip: which clips a mean saw, and how presets compare on the same clips.

A video level's mean is a mean over the clips its episodes showed. This reads ``recipes/eval_cvdmc.py``'s
``episodes.csv`` files and writes, for one mode:

- per preset, the mean over seeds of each seed's mean over the episodes that showed the clips of each subset
  (``--subsets 0-4,5-14,0-49``: the clips 0-4, 5-14 and all 50), so a subset's ordering can be read beside the
  whole set's;
- per pair of presets, the paired difference on the whole set: each episode of one preset against the same seed's
  episode of the other (same test env seed, same episode: the same initial state and the same clip), averaged
  per clip, with a 95 % bootstrap interval over clips (clips resampled, their seeds kept together), and each
  training seed's mean difference beside it (the interval does not resample seeds: the column says whether they
  agree).

The clip of an episode is the ``clip`` column (written since it exists); files written before it take
``--clips-from-seed N``: the walk of an N-clip folder, clip ``(env_seed + episode) % N``
(:class:`~torchrl_pqda.envs.distraction.VisualDistraction`).

``--labels`` names each file's rows (runs of one preset, told apart by their file), ``--seed`` keeps one training
seed (runs of one seed share their test env seed, so every pair of them is paired).

Usage:
    python recipes/clip_table.py results/study/video_hard_50clips/episodes.csv --mode video_hard \\
        --subsets 0-4,5-14,0-49 --clips-from-seed 50 --out results/study/video_hard_50clips/clips.md
    python recipes/clip_table.py results/diagnostic/{static,per_frame}/pqda-s0/final/episodes.csv \\
        --labels static,per_frame --subsets 0-49
"""

from __future__ import annotations

import argparse
import csv
import itertools
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from torchrl_pqda.evaluation.aggregate import stratified_bootstrap_ci


def read_episodes(paths: list[str], mode: str, clips_from_seed: int | None, labels: list[str] | None = None,
                  seed: str | None = None) -> list[dict]:
    """The records of ``mode`` (of training seed ``seed``, if given) with an integer ``clip`` each; with
    ``labels`` (one per file), a file's rows are named ``<label>`` (``<label>/<preset>`` where it holds several)."""
    if labels is not None and len(labels) != len(paths):
        raise ValueError(f"--labels names {len(labels)} files, got {len(paths)} episodes files")
    rows = []
    for i, path in enumerate(paths):
        with open(path) as f:
            mine = [r for r in csv.DictReader(f) if r["mode"] == mode and seed in (None, r["train_seed"])]
        if labels is not None:
            several = len({r["preset"] for r in mine}) > 1
            for r in mine:
                r["preset"] = f"{labels[i]}/{r['preset']}" if several else labels[i]
        rows += mine
    if not rows:
        raise ValueError(f"no episodes of mode {mode!r} in {paths}")
    for r in rows:
        if r.get("clip") not in (None, ""):
            r["clip"] = int(r["clip"])
        elif clips_from_seed:
            r["clip"] = (int(r["env_seed"]) + int(r["episode"])) % clips_from_seed
        else:
            raise ValueError(f"{r.get('checkpoint')}: episodes without a clip column; pass --clips-from-seed N "
                             f"(the number of clips of the folder they walked)")
    return rows


def parse_subsets(text: str) -> list[tuple[int, int]]:
    """``"0-4,5-14"`` -> ``[(0, 4), (5, 14)]`` (inclusive)."""
    subsets = []
    for part in text.split(","):
        low, _, high = part.partition("-")
        try:
            subsets.append((int(low), int(high or low)))
        except ValueError:
            raise ValueError(f"--subsets takes ranges like 0-4,5-14, got {part!r}") from None
    return subsets


def subset_table(rows: list[dict], subsets: list[tuple[int, int]]) -> list[str]:
    """``preset | clips a-b | ...``: the mean over seeds of each seed's mean over the subset's episodes."""
    by = defaultdict(list)  # (preset, seed, subset) -> returns
    for r in rows:
        for s in subsets:
            if s[0] <= r["clip"] <= s[1]:
                by[r["preset"], r["train_seed"], s].append(float(r["return"]))
    presets = sorted({r["preset"] for r in rows})
    head = "| preset | " + " | ".join(f"clips {a}-{b}" for a, b in subsets) + " |"
    lines = [head, "|---|" + "---:|" * len(subsets)]
    for p in presets:
        cells = []
        for s in subsets:
            seeds = [np.mean(v) for (pp, _, ss), v in sorted(by.items()) if pp == p and ss == s]
            if not seeds:
                cells.append("-")
            elif len(seeds) == 1:  # no spread over one seed: as aggregate's tables, not "± 0"
                cells.append(f"{seeds[0]:.0f} (1 seed)")
            else:
                cells.append(f"{np.mean(seeds):.0f} ± {np.std(seeds):.0f} ({len(seeds)} seeds)")
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return lines


def paired_table(rows: list[dict], reps: int) -> list[str]:
    """``a - b | clips | mean difference | 95 % interval over clips | clips where a > b | each seed's mean
    difference``: the interval resamples clips only, so the last column shows whether the seeds agree."""
    returns = {(r["preset"], r["train_seed"], r["env_seed"], int(r["episode"])): (r["clip"], float(r["return"]))
               for r in rows}
    head = ("| a - b | clips | pairs | mean of per-clip differences | 95 % interval (clips resampled) | clips a > b "
            "| per training seed |")
    lines = [head, "|---|---:|---:|---:|---|---:|---|"]
    for a, b in itertools.combinations(sorted({r["preset"] for r in rows}), 2):
        per_clip, per_seed = defaultdict(list), defaultdict(list)
        for (p, seed, env_seed, episode), (clip, value) in returns.items():
            other = returns.get((b, seed, env_seed, episode)) if p == a else None
            if other is not None:
                per_clip[clip].append(value - other[1])
                per_seed[int(seed)].append(value - other[1])
        if not per_clip:
            continue
        diffs = np.array([np.mean(v) for _, v in sorted(per_clip.items())])
        low, high = stratified_bootstrap_ci(diffs, np.mean, reps=reps)
        pairs = sum(len(v) for v in per_clip.values())
        seeds = ", ".join(f"s{seed} {np.mean(v):+.0f}" for seed, v in sorted(per_seed.items()))
        lines.append(f"| {a} - {b} | {diffs.size} | {pairs} | {diffs.mean():+.0f} | [{low:+.0f}, {high:+.0f}] | "
                     f"{int((diffs > 0).sum())} of {diffs.size} | {seeds} |")
    return lines


def main(argv: list[str] | None = None) -> list[str]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("episodes", nargs="+", help="episodes.csv files of recipes/eval_cvdmc.py")
    p.add_argument("--mode", default="video_hard", help="the video mode to read")
    p.add_argument("--subsets", default="0-4,5-14,0-99", help="clip ranges, inclusive, comma-separated")
    p.add_argument("--clips-from-seed", type=int, default=None,
                   help="files without a clip column: the clip count N of the folder they walked")
    p.add_argument("--labels", default=None,
                   help="comma-separated names, one per file (runs of one preset told apart by their file)")
    p.add_argument("--seed", default=None, help="only the episodes of this training seed")
    p.add_argument("--reps", type=int, default=10_000, help="bootstrap replicates")
    p.add_argument("--out", default=None, help="markdown file to write (default: print only)")
    args = p.parse_args(argv)
    labels = None if args.labels is None else args.labels.split(",")
    rows = read_episodes(args.episodes, args.mode, args.clips_from_seed, labels, args.seed)
    command = "python recipes/clip_table.py " + " ".join(sys.argv[1:] if argv is None else argv)
    clips = sorted({r["clip"] for r in rows})
    seen = (f"{args.mode}: {len(rows)} episodes over clips {clips[0]}-{clips[-1]} ({len(clips)} distinct). Per "
            "preset, mean ± std over seeds of each seed's mean over a subset's episodes:")
    paired = "Paired on the same seed, episode and clip; the interval resamples clips:"
    lines = [f"`{command}`", "", seen, "", *subset_table(rows, parse_subsets(args.subsets)), "",
             paired, "", *paired_table(rows, args.reps)]
    print("\n".join(lines))
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text("\n".join(lines) + "\n")
        print(f"wrote {args.out}")
    return lines


if __name__ == "__main__":
    main()
