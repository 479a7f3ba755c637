"""The invariance probe and the returns of runs, side by side at chosen frames: markdown tables.

Reads each run's csv logs (a run dir, or one kept by ``recipes/keep_runs.py``):
``scalars/eval/return_<mode>.csv``, ``scalars/probe/ratio_<view>.csv`` and ``scalars/probe/action_gap_<view>.csv``
(the mean ``|mu(s) - mu(view(s))|`` of the policy's actions on the probe's states). A run that has not reached a
frame shows ``-`` there. Runs with a final evaluation (``<run>/final/episodes.csv``, ``recipes/eval_cvdmc.py --out
<run>/final``) get a second table: per mode, the episodes, the clips they showed, mean ± std over episodes and a
95 % bootstrap interval of the mean. Runs that logged the consistency term's Q gaps (``scalars/train/q_gap*.csv``,
``PAQCLoss``) get a third: the means of what they logged since the previous frame shown, beside the clean Q, so
that PAQC's gap splits into the part the augmentation moves (``q_gap_view``) and the buffer action's part
(``q_gap_action``).

Usage:
    python recipes/probe_curves.py results/diagnostic/*/pqda-s0 --frames 16000,40000,70000,100000 \\
        --out results/diagnostic
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from torchrl_pqda.evaluation.aggregate import stratified_bootstrap_ci
from torchrl_pqda.runner.run_logs import read_scalars


def table(runs: list[Path], frames: list[int]) -> list[str]:
    """Rows ``run | frames | returns ... | probe ratios ... | probe action gaps ...`` for every run and frame it
    logged."""
    logs = {run: {**{f"eval/{k}": dict(v) for k, v in read_scalars(run, "eval").items()},
                  **{f"probe/{k}": dict(v) for k, v in read_scalars(run, "probe").items()}} for run in runs}
    columns = sorted({k for log in logs.values() for k in log if k.startswith("eval/return_")})
    for probed in ("probe/ratio_", "probe/action_gap_"):
        columns += sorted({k for log in logs.values() for k in log if k.startswith(probed)})
    names = [c.removeprefix("eval/").removeprefix("probe/") for c in columns]
    lines = ["| run | frames | " + " | ".join(names) + " |", "|---|---:|" + "---:|" * len(names)]
    for run, log in logs.items():
        for f in frames:
            cells = [log.get(c, {}).get(f) for c in columns]
            if all(v is None for v in cells):
                continue
            shown = ["-" if v is None else f"{v:.2f}" if c.startswith("probe/") else f"{v:.0f}"
                     for c, v in zip(columns, cells)]
            lines.append(f"| {run.parent.name}/{run.name} | {f} | " + " | ".join(shown) + " |")
    return lines


def final_table(runs: list[Path]) -> list[str]:
    """Rows ``run | mode | episodes | clips | mean ± std | 95 % interval`` of the runs' final evaluations."""
    lines = []
    for run in runs:
        episodes = run / "final" / "episodes.csv"
        if not episodes.is_file():
            continue
        with episodes.open() as f:
            rows = list(csv.DictReader(f))
        for mode in dict.fromkeys(r["mode"] for r in rows):
            returns = np.array([float(r["return"]) for r in rows if r["mode"] == mode])
            clips = {r.get("clip") for r in rows if r["mode"] == mode} - {None, ""}
            low, high = stratified_bootstrap_ci(returns, np.mean, reps=10_000)
            lines.append(f"| {run.parent.name}/{run.name} | {mode} | {returns.size} | {len(clips) or '-'} | "
                         f"{returns.mean():.0f} ± {returns.std():.0f} | [{low:.0f}, {high:.0f}] |")
    head = ["| run | mode | episodes | clips | mean ± std over episodes | 95 % interval of the mean |",
            "|---|---|---:|---:|---:|---:|"]
    return head + lines if lines else []


GAPS = ("q_mean", "q_gap", "q_gap_view", "q_gap_action")


def gap_table(runs: list[Path], frames: list[int]) -> list[str]:
    """Rows ``run | frames | q_mean | q_gap | q_gap_view | q_gap_action``: each the mean of the values logged
    in ``(previous frame shown, frame]`` (``-`` where a run did not log it, as SVEA's ``q_gap_*``)."""
    lines = []
    for run in runs:
        logs = read_scalars(run, "train")
        if "q_gap" not in logs:
            continue
        for low, high in zip([0, *frames], frames):
            means = [[v for f, v in logs.get(k, []) if low < f <= high] for k in GAPS]
            if not means[1]:
                continue
            shown = [f"{np.mean(v):.2f}" if v else "-" for v in means]
            lines.append(f"| {run.parent.name}/{run.name} | {low}-{high} | " + " | ".join(shown) + " |")
    head = ["| run | frames | " + " | ".join(GAPS) + " |", "|---|---|" + "---:|" * len(GAPS)]
    return head + lines if lines else []


def main(argv: list[str] | None = None) -> list[str]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run dirs (or kept runs)")
    p.add_argument("--frames", default="40000,70000,100000", help="frames to show, comma-separated")
    p.add_argument("--out", default=None, help="folder: the table is <out>/probe.md (default: print only)")
    args = p.parse_args(argv)
    runs = [Path(r) for r in args.runs]
    command = "python recipes/probe_curves.py " + " ".join(sys.argv[1:] if argv is None else argv)
    frames = sorted(dict.fromkeys(int(f) for f in args.frames.split(",")))
    lines = [f"`{command}`", "", *table(runs, frames)]
    final = final_table(runs)
    if final:
        note = "Final evaluation (`<run>/final`, `recipes/eval_cvdmc.py`; one seed: the interval is over episodes):"
        lines += ["", note, "", *final]
    gaps = gap_table(runs, frames)
    if gaps:
        note = ("The consistency term's Q gaps, each the mean of the values logged in the frames shown (`PAQCLoss`: "
                "`q_gap` = |Q(s, a) - Q(Aug(s), a*)|, a* = mu(Aug(s)) for PAQC and a for SVEA; `q_gap_view` = "
                "|Q(s, mu(s)) - Q(Aug(s), mu(Aug(s)))|; `q_gap_action` = |Q(s, a) - Q(s, mu(s))|):")
        lines += ["", note, "", *gaps]
    print("\n".join(lines))
    if args.out:
        out = Path(args.out) / "probe.md"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text("\n".join(lines) + "\n")
        print(f"wrote {out}")
    return lines


if __name__ == "__main__":
    main()
