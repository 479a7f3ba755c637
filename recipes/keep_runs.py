"""Keep what a study's report needs from its finished runs, as small files under ``results/``.

A run directory holds a checkpoint and a replay buffer (hundreds of MB, never committed) beside its logs; the
machine that trained it may not outlive the session. This copies, for each run, what
``recipes/aggregate.py`` and the study's wall-time table read, so that the report can be rebuilt from the
repository alone:

- ``<out>/<name>/config.yaml``: the run's resolved config (the recipe's copy, else hydra's);
- ``<out>/<name>/scalars/<group>/<scalar>.csv``: every csv-logged scalar (eval returns, losses, Q statistics);
- ``<out>/<name>.log``: ``recipes/study.sh``'s log of the run without its progress bars, except each segment's
  last one (its elapsed time is the segment's wall time when the segment has no end line).

Usage:
    python recipes/keep_runs.py runs/study/pqda-s1 runs/study/sac-s1 --out results/study/logs
    python recipes/keep_runs.py runs/study/*-s*/ --out results/study/logs --finished-only
"""

from __future__ import annotations

import argparse
import re
import shutil
from pathlib import Path

from torchrl_pqda.run_logs import find_config

BAR = re.compile(r"^.*?\d+/\d+ \[[\d:]+<[^\]]*\]")  # a tqdm bar: "pqda: 1%| | 1234/100000 [01:23<45:06, ...]"
STAMP = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ (start|finished|stopped)")


def condense_log(text: str) -> str:
    """The log without progress bars, except the last bar before each ``start``/``finished``/``stopped`` line
    and at the end."""
    out, last_bar = [], None
    for piece in re.split(r"[\r\n]+", text):
        bar = BAR.match(piece)
        if bar:
            last_bar, piece = bar.group().strip(), piece[bar.end():]  # what follows the bar on its line stays
        if STAMP.match(piece) and last_bar is not None:
            out.append(last_bar)
            last_bar = None
        if piece.strip():
            out.append(piece.rstrip())
    if last_bar is not None:
        out.append(last_bar)
    return "\n".join(out) + "\n"


def keep_run(run_dir: Path, out: Path) -> Path:
    """Copy ``run_dir``'s config, scalars and condensed log to ``out/<run_dir.name>``; returns that folder.

    Raises:
        FileNotFoundError: the run has no saved config or no csv scalars.
    """
    config = find_config(run_dir)
    scalars = sorted((run_dir / "scalars").rglob("*.csv"))
    if not scalars:
        raise FileNotFoundError(f"run {str(run_dir)!r} has no csv scalars under scalars/: is it a csv-logged run?")
    dest = out / run_dir.name
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    shutil.copyfile(config, dest / "config.yaml")
    for f in scalars:
        target = dest / f.relative_to(run_dir)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(f, target)
    log = run_dir.with_name(run_dir.name + ".log")  # recipes/study.sh writes it beside the run dir
    if log.is_file():
        (out / log.name).write_text(condense_log(log.read_text(errors="replace")))
    return dest


def main(argv: list[str] | None = None) -> list[Path]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run directories")
    p.add_argument("--out", default="results/study/logs", help="where the kept runs go")
    p.add_argument("--finished-only", action="store_true",
                   help="skip runs without recipes/study.sh's <run_dir>.finished beside them")
    args = p.parse_args(argv)
    Path(args.out).mkdir(parents=True, exist_ok=True)  # the report aggregates it even when none is finished yet
    kept = []
    for run in (Path(r.rstrip("/")) for r in args.runs):
        if not run.is_dir():
            raise FileNotFoundError(f"no such run directory: {str(run)!r}")
        if args.finished_only and not run.with_name(run.name + ".finished").is_file():
            print(f"{run}: not finished, skipped")
            continue
        kept.append(keep_run(run, Path(args.out)))
        print(f"{run} -> {kept[-1]}")
    return kept


if __name__ == "__main__":
    main()
