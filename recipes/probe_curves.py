"""The invariance probe and the returns of runs, side by side at chosen frames: one markdown table.

Reads each run's csv logs (a run dir, or one kept by ``recipes/keep_runs.py``): ``scalars/probe/ratio_<view>.csv``
and ``scalars/eval/return_<mode>.csv``. A run that has not reached a frame shows ``-`` there.

Usage:
    python recipes/probe_curves.py results/diagnostic/*/pqda-s0 --frames 16000,40000,70000,100000 \
        --out results/diagnostic
"""

from __future__ import annotations

import argparse
from pathlib import Path

from torchrl_pqda.runner.run_logs import read_scalars


def table(runs: list[Path], frames: list[int]) -> list[str]:
    """Rows ``run | frames | returns ... | probe ratios ...`` for every run and frame it logged."""
    logs = {run: {**{f"eval/{k}": dict(v) for k, v in read_scalars(run, "eval").items()},
                  **{f"probe/{k}": dict(v) for k, v in read_scalars(run, "probe").items()}} for run in runs}
    columns = sorted({k for log in logs.values() for k in log if k.startswith("eval/return_")})
    columns += sorted({k for log in logs.values() for k in log if k.startswith("probe/ratio_")})
    names = [c.removeprefix("eval/").removeprefix("probe/") for c in columns]
    lines = ["| run | frames | " + " | ".join(names) + " |", "|---|---:|" + "---:|" * len(names)]
    for run, log in logs.items():
        for f in frames:
            cells = [log.get(c, {}).get(f) for c in columns]
            if all(v is None for v in cells):
                continue
            shown = ["-" if v is None else f"{v:.2f}" if "ratio" in c else f"{v:.0f}" for c, v in zip(columns, cells)]
            lines.append(f"| {run.parent.name}/{run.name} | {f} | " + " | ".join(shown) + " |")
    return lines


def main(argv: list[str] | None = None) -> list[str]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run dirs (or kept runs)")
    p.add_argument("--frames", default="40000,70000,100000", help="frames to show, comma-separated")
    p.add_argument("--out", default=None, help="folder: the table is <out>/probe.md (default: print only)")
    args = p.parse_args(argv)
    lines = table([Path(r) for r in args.runs], [int(f) for f in args.frames.split(",")])
    print("\n".join(lines))
    if args.out:
        out = Path(args.out) / "probe.md"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text("\n".join(lines) + "\n")
        print(f"wrote {out}")
    return lines


if __name__ == "__main__":
    main()
