"""Learning curves of recipe runs: eval return vs environment frames, from each run's csv logs.

    python recipes/plot_runs.py runs/curve-sac-cartpole-s0 runs/curve-pqda-cartpole-s0 --out results/learning/cartpole

Writes ``<out>.png`` (curves), ``<out>.csv`` (run, frames, mode, return) and ``<out>.md`` (the table), each with
the command that made it.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path


def read_curves(run_dir: Path) -> dict[str, list[tuple[int, float]]]:
    """``{mode: [(frames, return), ...]}`` from ``run_dir/scalars/eval/return_<mode>.csv``."""
    files = sorted((run_dir / "scalars" / "eval").glob("return_*.csv"))
    if not files:
        raise FileNotFoundError(f"No eval logs under {str(run_dir / 'scalars' / 'eval')!r}: is it a csv-logged run?")
    curves = {}
    for f in files:
        rows = [line.split(",") for line in f.read_text().split()]
        curves[f.stem.removeprefix("return_")] = [(int(float(x)), float(y)) for x, y in rows]
    return curves


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run directories (the recipe's run_dir)")
    p.add_argument("--out", default="results/learning/curves")
    p.add_argument("--title", default="")
    args = p.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    command = "python " + " ".join(sys.argv)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    curves = {Path(r).name: read_curves(Path(r)) for r in args.runs}
    fig, ax = plt.subplots(figsize=(6, 4))
    rows = []
    for run, by_mode in curves.items():
        for mode, points in by_mode.items():
            ax.plot(*zip(*points), marker="o", label=f"{run} ({mode})")
            rows += [(run, frames, mode, ret) for frames, ret in points]
    ax.set_xlabel("environment frames")
    ax.set_ylabel("eval return (deterministic policy)")
    ax.set_title(args.title or command.split(" --out")[0][-80:], fontsize=8)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)
    with out.with_suffix(".csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["run", "frames", "mode", "return"])
        writer.writerows(rows)
    frames = sorted({r[1] for r in rows})
    names = [(run, mode) for run, by_mode in curves.items() for mode in by_mode]
    table = {(r[0], r[2], r[1]): r[3] for r in rows}
    lines = [f"`{command}`", "", "| frames | " + " | ".join(f"{run} ({mode})" for run, mode in names) + " |",
             "|---:|" + "---:|" * len(names)]
    for fr in frames:
        cells = [f"{table[(run, mode, fr)]:.1f}" if (run, mode, fr) in table else "" for run, mode in names]
        lines.append(f"| {fr} | " + " | ".join(cells) + " |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
