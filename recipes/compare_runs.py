"""A few runs side by side, every logged scalar: the check that one setting trains like another (bf16 vs fp32).

    python recipes/compare_runs.py runs/parity8k/pqda-fp32-s0 runs/parity8k/pqda-bf16-s0 \\
        --out results/learning/parity-bf16-8k

``recipes/aggregate.py`` answers "which preset scores more, over seeds"; this answers "do these runs train
alike": each run's eval returns and train scalars (losses, alpha, entropy, Q) at every frame count they were
logged at, as a table and one plot per scalar. Runs are named by their preset (``preset``) and seed.

Writes under ``--out``: ``compare.md`` (the command and the tables), ``compare.csv`` (run, group, scalar,
frames, value) and ``compare.png``.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from torchrl_pqda.runner.run_logs import read_run_info, read_scalars


def load(run_dirs: list[str]) -> dict[str, dict[str, list[tuple[int, float]]]]:
    """``{run name: {"<group>/<scalar>": [(frames, value), ...]}}`` for the eval and train scalars of each run."""
    runs = {}
    for run_dir in run_dirs:
        info = read_run_info(run_dir)
        name = f"{info['preset']} s{info['seed']}"
        if name in runs:
            raise ValueError(f"two runs are both {name!r}: give them distinct presets or seeds")
        runs[name] = {f"{g}/{k}": v for g in ("eval", "train") for k, v in read_scalars(run_dir, g).items()}
        if not runs[name]:
            raise FileNotFoundError(f"{run_dir!r} has no csv scalars under scalars/eval or scalars/train")
    return runs


def table(runs: dict, scalar: str) -> list[str]:
    """One row per frame count any run logged ``scalar`` at, one column per run."""
    names = list(runs)
    values = {n: dict(runs[n].get(scalar, [])) for n in names}
    frames = sorted({f for v in values.values() for f in v})
    lines = [f"| {scalar} at frames | " + " | ".join(names) + " |", "|---:|" + "---:|" * len(names)]
    for f in frames:
        cells = [f"{values[n][f]:.4g}" if f in values[n] else "" for n in names]
        lines.append(f"| {f} | " + " | ".join(cells) + " |")
    return lines + [""]


def plot(runs: dict, scalars: list[str], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = 4
    rows = -(-len(scalars) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.8 * rows), squeeze=False)
    for ax, scalar in zip(axes.flat, scalars):
        for name, logs in runs.items():
            if logs.get(scalar):
                ax.plot(*zip(*logs[scalar]), marker=".", label=name)
        ax.set_title(scalar, fontsize=9)
        ax.set_xlabel("environment frames", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(scalars):]:
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run directories of recipes/pqda_sac.py (csv logger)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--title", default="")
    args = p.parse_args(argv)
    runs = load(args.runs)
    scalars = sorted({s for logs in runs.values() for s in logs}, key=lambda s: (not s.startswith("eval/"), s))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    command = "python recipes/compare_runs.py " + " ".join(sys.argv[1:] if argv is None else argv)
    lines = [f"Command: `{command}`", "", f"Runs: {', '.join(f'{n} ({d})' for n, d in zip(runs, args.runs))}", ""]
    for scalar in scalars:
        lines += table(runs, scalar)
    (out / "compare.md").write_text("\n".join(lines))
    with (out / "compare.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["run", "scalar", "frames", "value"])
        writer.writerows([name, s, fr, v] for name, logs in runs.items() for s, pts in logs.items() for fr, v in pts)
    plot(runs, scalars, out / "compare.png", args.title)
    print("\n".join(lines))
    return runs


if __name__ == "__main__":
    main()
