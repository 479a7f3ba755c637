"""Keep what a study's report needs from its finished runs, as small files under ``results/``.

A run directory holds a checkpoint and a replay buffer (hundreds of MB, never committed) beside its logs; the
machine that trained it may not outlive the session. This copies, for each run, what
``recipes/aggregate.py`` and the study's wall-time table read, so that the report can be rebuilt from the
repository alone:

- ``<out>/<name>/config.yaml``: the run's resolved config (the recipe's copy, else hydra's);
- ``<out>/<name>/scalars/<group>/<scalar>.csv``: every csv-logged scalar (eval returns, losses, Q statistics);
- ``<out>/<name>.log``: ``recipes/study.sh``'s log of the run without its progress bars, except each segment's
  last one (its elapsed time is the segment's wall time when the segment has no end line).

The same run kept again (it was resumed since) replaces its kept logs and keeps its final evaluation; another run of
the same name, one that started from zero at another time (its log's last ``start ... resume=false`` line), is
refused unless ``--force``.

``--walltime FILE`` then writes a table of each kept log's wall time (its segments, from their start lines to their
end lines) to FILE.

Usage:
    python recipes/keep_runs.py runs/study/pqda-s1 runs/study/sac-s1 --out results/study/logs
    python recipes/keep_runs.py runs/study/*-s*/ --out results/study/logs --finished-only \\
        --walltime results/study/walltime.md
    python recipes/keep_runs.py --out results/study/logs --walltime results/study/walltime.md  # the table only
"""

from __future__ import annotations

import argparse
import re
import shutil
from datetime import datetime
from pathlib import Path

from torchrl_pqda.runner.run_logs import find_config, is_finished

BAR = re.compile(r"^.*?\d+/\d+ \[[\d:]+<[^\]]*\]")  # a tqdm bar: "pqda: 1%| | 1234/100000 [01:23<45:06, ...]"
#: A kept run's final evaluation (``recipes/eval_cvdmc.py --out <kept run>/final``), which keeping the run again keeps.
FINAL = "final"
STAMP = re.compile(r"^(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ) (start|finished|stopped)", re.MULTILINE)
ELAPSED = re.compile(r"\[(?:(\d+):)?(\d+):(\d\d)<")  # a tqdm bar's elapsed time: [1:02:03< or [02:03<
FRESH = re.compile(r"^(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ) start \S+ resume=false\b", re.MULTILINE)


def started_at(log: str) -> str | None:
    """When the run a log describes started from zero: its last ``start ... resume=false`` line's time stamp
    (``recipes/study.sh`` appends a run restarted from zero in the same folder to the same log); None without one."""
    starts = FRESH.findall(log)
    return starts[-1] if starts else None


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


def keep_run(run_dir: Path, out: Path, force: bool = False) -> Path:
    """Copy ``run_dir``'s config, scalars and condensed log to ``out/<run_dir.name>``; returns that folder.

    The same run kept again (its log's start from zero is the kept log's) replaces its logs and keeps its final
    evaluation. Another run of the same name (another start from zero) is refused unless ``force``, which replaces
    its final evaluation too, since that evaluated the other run.

    Raises:
        FileNotFoundError: the run has no saved config or no csv scalars.
        FileExistsError: ``out`` holds another run of the same name and ``force`` is not set.
    """
    config = find_config(run_dir)
    scalars = sorted((run_dir / "scalars").rglob("*.csv"))
    if not scalars:
        raise FileNotFoundError(f"run {str(run_dir)!r} has no csv scalars under scalars/: is it a csv-logged run?")
    dest = out / run_dir.name
    log = run_dir.with_name(run_dir.name + ".log")  # recipes/study.sh writes it beside the run dir
    kept_log = out / log.name
    new_start = started_at(log.read_text(errors="replace")) if log.is_file() else None
    old_start = started_at(kept_log.read_text(errors="replace")) if kept_log.is_file() else None
    other_run = None not in (new_start, old_start) and new_start != old_start
    if other_run and not force:
        raise FileExistsError(
            f"{str(dest)!r} holds another run of the same name (started from zero at {old_start}; {str(run_dir)!r} "
            f"at {new_start}): pass --force to replace it and its final evaluation, or keep this run under "
            f"another --out")
    dest.mkdir(parents=True, exist_ok=True)
    for old in dest.iterdir():  # a run kept again replaces its logs; its final evaluation (FINAL) stays
        if old.name != FINAL or other_run:
            shutil.rmtree(old) if old.is_dir() else old.unlink()
    shutil.copyfile(config, dest / "config.yaml")
    for f in scalars:
        target = dest / f.relative_to(run_dir)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(f, target)
    if log.is_file():
        kept_log.write_text(condense_log(log.read_text(errors="replace")))
    return dest


def wall_time(log: str) -> dict:
    """A condensed log's wall time: ``segments`` (start lines), ``seconds`` (each segment from its start line to
    its end line, or, killed without an end line, its last bar's elapsed time), ``open_segments`` (those without
    an end line) and ``finished``."""
    marks = list(STAMP.finditer(log))
    when = lambda mark: datetime.strptime(mark.group(1), "%Y-%m-%dT%H:%M:%SZ")
    seconds, open_segments, finished = 0.0, 0, False
    for m, nxt in zip(marks, marks[1:] + [None]):
        if m.group(2) != "start":
            continue
        if nxt is not None and nxt.group(2) != "start":
            seconds += (when(nxt) - when(m)).total_seconds()
            finished |= nxt.group(2) == "finished"
            continue
        bars = list(ELAPSED.finditer(log, m.end(), nxt.start() if nxt else len(log)))
        if bars:
            h, mi, s = bars[-1].groups()
            seconds += int(h or 0) * 3600 + int(mi) * 60 + int(s)
        open_segments += 1
    return {"segments": sum(m.group(2) == "start" for m in marks), "seconds": seconds,
            "open_segments": open_segments, "finished": finished}


def walltime_table(kept: Path) -> str:
    """A markdown table of the wall time of each log kept in ``kept``; runs kept without a log are listed too."""
    rows = ["| run | segments | wall (h:mm) | finished | note |", "|---|---|---|---|---|"]
    for log in sorted(kept.glob("*.log")):
        w = wall_time(log.read_text(errors="replace"))
        note = (f"{w['open_segments']} segment(s) without an end line: their progress bar's last elapsed time"
                if w["open_segments"] else "")
        hours, minutes = divmod(int(w["seconds"]) // 60, 60)
        rows.append(f"| {log.stem} | {w['segments']} | {hours}:{minutes:02d} | {w['finished']} | {note} |")
    rows += [f"| {d.name} | | | | no log kept (see {kept / 'README.md'}) |" for d in sorted(kept.iterdir())
             if d.is_dir() and not d.with_name(d.name + ".log").is_file()]
    return (f"Wall time per run (recipes/study.sh's logs, kept in {kept})\n\n"
            + "\n".join(rows) + "\n")


def main(argv: list[str] | None = None) -> list[Path]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="*", help="run directories")
    p.add_argument("--out", default="results/study/logs", help="where the kept runs go")
    p.add_argument("--finished-only", action="store_true",
                   help="skip runs whose last finished evaluation is not at their budget's end")
    p.add_argument("--walltime", metavar="FILE", help="then write the wall-time table of every log kept in --out")
    p.add_argument("--force", action="store_true",
                   help="replace a kept run of the same name that is another run (its logs and final evaluation)")
    args = p.parse_args(argv)
    Path(args.out).mkdir(parents=True, exist_ok=True)  # the report aggregates it even when none is finished yet
    kept = []
    for run in (Path(r.rstrip("/")) for r in args.runs):
        if not run.is_dir():
            raise FileNotFoundError(f"no such run directory: {str(run)!r}")
        if args.finished_only and not is_finished(run):
            print(f"{run}: not finished, skipped")
            continue
        kept.append(keep_run(run, Path(args.out), force=args.force))
        print(f"{run} -> {kept[-1]}")
    if args.walltime:
        Path(args.walltime).write_text(walltime_table(Path(args.out)))
        print(Path(args.walltime).read_text())
    return kept


if __name__ == "__main__":
    main()
