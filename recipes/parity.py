"""Learning parity of two settings (bf16 against fp32): the same presets and seeds, final returns against the
spread between seeds.

    python recipes/parity.py runs/study runs/parity-fp32 --frames 40000 --presets sac pqda \\
        --out results/learning/parity

Each of the two paths is searched for run directories of ``recipes/pqda_sac.py`` (csv logger), as
``recipes/aggregate.py`` does; each side is named by its runs' ``precision`` field (``--names`` overrides). A
longer run counts by its first ``--frames`` (the three-seed study's 100k-frame bf16 runs against 40k-frame fp32
ones: same buffer capacity, eval period and episodes), so every run must have evaluated at ``--frames`` exactly.
Only the seeds both sides have are compared, per preset.

The verdict, per preset: the final return (eval at ``--frames``, mode ``--mode``) of each seed; the two sides
*differ beyond the seed spread* when the gap between their means exceeds the larger of the two sides' seed
ranges (max - min over seeds): a gap larger than the distance between seeds of one setting. The means of
``train/q_gap`` (presets with a consistency term) and ``train/q_mean`` over the logged updates up to ``--frames``
are compared the same way (bf16's PAQC gap stayed lower in a one-seed 8k-frame check,
``results/learning/parity-bf16-8k``; its mean Q drifted lower than fp32's in ``bench/precision_drift.py``).

Writes under ``--out``: ``parity.md`` (the command, the runs, the verdicts and the curves' table),
``parity.csv`` (side, preset, seed, frames, return: every eval point up to ``--frames``) and ``parity.png``.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from torchrl_pqda.runner.run_logs import find_config, read_eval_points, read_scalars

#: train scalars compared by their mean over the logged updates: the clean-vs-augmented Q gap and the mean Q
TRAIN_SCALARS = ("q_gap", "q_mean")


def run_precision(run_dir: str) -> str:
    """A run's ``precision`` field (runs from before the field trained in fp32)."""
    from omegaconf import OmegaConf

    return str(OmegaConf.select(OmegaConf.load(find_config(run_dir)), "precision", default="fp32"))


def read_side(path: str, task: str, mode: str, frames: int, presets: list[str]) -> dict:
    """``{(preset, seed): {"run", "precision", "curve": [(frames, return)], <train scalar>: mean or None}}`` of
    the runs under ``path``, curves and train scalars cut at ``frames``.

    Raises:
        FileNotFoundError: no run of ``presets`` under ``path``.
        ValueError: a run has not evaluated at ``frames`` (too short, or another eval period).
    """
    runs: dict = {}
    for p in read_eval_points([path]):
        if p["task"] != task or p["mode"] != mode or p["preset"] not in presets:
            continue
        run = runs.setdefault((p["preset"], p["seed"]), {"run": p["run"], "curve": []})
        if p["frames"] <= frames:
            run["curve"].append((p["frames"], p["return"]))
    if not runs:
        raise FileNotFoundError(f"no {task} run of presets {presets} with mode {mode!r} eval logs under {path!r}")
    for run in runs.values():
        run["curve"].sort()
        if not run["curve"] or run["curve"][-1][0] != frames:
            done = run["curve"][-1][0] if run["curve"] else None
            raise ValueError(f"run {run['run']!r} has no eval at {frames} frames (its last at or before: {done}); "
                             "let it reach --frames, or compare at a frame count both sides evaluated at")
        run["precision"] = run_precision(run["run"])
        train = read_scalars(run["run"], "train")
        for name in TRAIN_SCALARS:
            values = [v for f, v in train.get(name, []) if f <= frames]
            run[name] = float(np.mean(values)) if values else None
    return runs


def side_name(runs: dict, path: str) -> str:
    names = sorted({r["precision"] for r in runs.values()})
    if len(names) != 1:
        raise ValueError(f"the runs under {path!r} mix precisions {names}: compare one setting per side (--names)")
    return names[0]


def verdict(a: list[float], b: list[float], names: tuple[str, str], what: str) -> tuple[str, dict]:
    """The sentence and figures of one comparison: means, seed ranges, and whether the gap exceeds them."""
    gap = float(np.mean(b) - np.mean(a))
    spread = max(float(np.ptp(a)), float(np.ptp(b)))
    # one seed a side has no spread to measure the gap against: no verdict (None), rather than "beyond" a 0 range
    beyond = abs(gap) > spread if min(len(a), len(b)) > 1 else None
    stats = {"mean_" + names[0]: float(np.mean(a)), "mean_" + names[1]: float(np.mean(b)), "gap": gap,
             "spread": spread, "beyond": beyond}
    judged = {True: "**differ beyond the spread between seeds**.", False: "within the spread between seeds.",
              None: "one seed on a side, so no spread between seeds to judge the gap by: no verdict."}[beyond]
    sentence = (f"{what}: {names[1]} {np.mean(b):.4g} vs {names[0]} {np.mean(a):.4g} (gap {gap:+.4g}), seed "
                f"spread {spread:.4g}: " + judged)
    return sentence, stats


def curves_table(sides: dict, preset: str, seeds: list[int]) -> list[str]:
    names = list(sides)
    frames = sorted({f for runs in sides.values() for s in seeds for f, _ in runs[(preset, s)]["curve"]})
    cols = [f"{n} s{s}" for n in names for s in seeds]
    lines = [f"| {preset}: eval return at frames | " + " | ".join(cols) + " |", "|---:|" + "---:|" * len(cols)]
    for f in frames:
        cells = [f"{dict(sides[n][(preset, s)]['curve']).get(f, float('nan')):.1f}" for n in names for s in seeds]
        lines.append(f"| {f} | " + " | ".join(cells) + " |")
    return lines + [""]


def plot(sides: dict, pairs: dict, path: Path, frames: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(pairs), figsize=(5 * len(pairs), 3.5), squeeze=False)
    for ax, (preset, seeds) in zip(axes[0], pairs.items()):
        for (name, runs), colour in zip(sides.items(), ("tab:blue", "tab:orange")):
            curves = [runs[(preset, s)]["curve"] for s in seeds]
            for c in curves:
                ax.plot(*zip(*c), color=colour, alpha=0.35, lw=1)
            x = [f for f, _ in curves[0]]
            mean = [np.mean([dict(c).get(f, np.nan) for c in curves]) for f in x]
            ax.plot(x, mean, color=colour, lw=2, label=f"{name} (mean of seeds {' '.join(map(str, seeds))})")
        ax.set_title(preset)
        ax.set_xlabel("environment frames")
        ax.set_ylabel("eval return")
        ax.set_xlim(0, frames)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paths", nargs=2, help="the two sides: a run dir or a folder of them each")
    p.add_argument("--frames", type=int, default=40_000, help="compare at this frame count (default: the cpu budget)")
    p.add_argument("--presets", nargs="+", default=["sac", "pqda"])
    p.add_argument("--task", default="cartpole-swingup")
    p.add_argument("--mode", default="train", help="the eval mode (return_<mode>.csv)")
    p.add_argument("--names", nargs=2, default=None, help="names of the two sides (default: their precision)")
    p.add_argument("--out", required=True, help="output folder")
    args = p.parse_args(argv)
    loaded = [read_side(path, args.task, args.mode, args.frames, args.presets) for path in args.paths]
    names = tuple(args.names or [side_name(runs, path) for runs, path in zip(loaded, args.paths)])
    if names[0] == names[1]:
        raise ValueError(f"both sides are {names[0]!r}: name them apart with --names")
    sides = dict(zip(names, loaded))
    pairs = {}
    for preset in args.presets:
        seeds = sorted({s for pr, s in loaded[0] if pr == preset} & {s for pr, s in loaded[1] if pr == preset})
        if not seeds:
            raise ValueError(f"preset {preset!r}: no seed that both {args.paths[0]!r} and {args.paths[1]!r} ran")
        pairs[preset] = seeds
    command = "python recipes/parity.py " + " ".join(sys.argv[1:] if argv is None else argv)
    lines = [f"Command: `{command}`", "",
             (f"Sides: {names[0]} = {args.paths[0]}, {names[1]} = {args.paths[1]}; {args.task}, eval mode "
              f"{args.mode!r}, compared at {args.frames} frames, on the seeds both sides ran. Rule: the sides differ "
              "beyond the seed spread when the gap between their means exceeds the larger of the two sides' seed "
              "ranges (max - min)."), ""]
    result = {}
    for preset, seeds in pairs.items():
        runs = [[side[(preset, s)] for s in seeds] for side in loaded]
        finals = [[r["curve"][-1][1] for r in side] for side in runs]
        sentence, stats = verdict(*finals, names, f"{preset}, final return at {args.frames} frames")
        lines += [f"## {preset}, seeds {' '.join(map(str, seeds))}", "",
                  "| seed | " + " | ".join(f"{n}: run" for n in names) + " | "
                  + " | ".join(f"{n}: final return" for n in names) + " |", "|---:|" + "---|" * 2 + "---:|" * 2]
        lines += [f"| {s} | {a['run']} | {b['run']} | {a['curve'][-1][1]:.1f} | {b['curve'][-1][1]:.1f} |"
                  for s, a, b in zip(seeds, *runs)]
        lines += ["", sentence, ""]
        result[preset] = {"seeds": seeds, "final": stats}
        for name in TRAIN_SCALARS:
            means = [[r[name] for r in side] for side in runs]
            if all(m is not None for side in means for m in side):
                sentence, stats = verdict(*means, names, f"{preset}, mean train/{name} up to {args.frames} frames")
                lines += [sentence, ""]
                result[preset][name] = stats
        lines += curves_table(sides, preset, seeds)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "parity.md").write_text("\n".join(lines))
    with (out / "parity.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["side", "preset", "seed", "frames", "return"])
        writer.writerows([n, pr, s, fr, r] for n, side in sides.items() for pr, seeds in pairs.items()
                         for s in seeds for fr, r in side[(pr, s)]["curve"])
    plot(sides, pairs, out / "parity.png", args.frames)
    print("\n".join(lines))
    return result


if __name__ == "__main__":
    main()
