"""Aggregate a sweep: per task, mode and preset, mean ± std over seeds and the IQM with a 95 % interval.

    python recipes/aggregate.py runs/sweep --out results/sweeps/cartpole
    python recipes/aggregate.py runs/sweep results/eval/sweep/episodes.csv --out results/sweeps/cartpole

Each path is searched recursively for
- run directories of ``recipes/pqda_sac.py`` (``<run_dir>/scalars/eval/return_<mode>.csv``, the csv logger's
  files; the preset, task and seed come from ``<run_dir>/config.yaml``, the recipe's copy, or from hydra's
  ``<run_dir>/hydra/.hydra/config.yaml`` for older runs), and
- ``episodes.csv`` files of ``recipes/eval_cvdmc.py`` (``make eval-cvdmc`` over the sweep's checkpoints); the
  video and colour source of each mode they record goes under the final table (episodes of one mode evaluated on
  different sources are refused: their returns cannot be averaged). With ``--later-wins`` a seed's mode found in
  several files is taken from the last path that holds it (a re-evaluation of one mode replacing the older one:
  ``results/study/summary_50clips/``); the replaced files are listed in ``summary.md``.

Per-seed scores first (the mean over a seed's evaluation episodes, or its curve's value), then over seeds:
DMControl-GB's mean ± std and rliable's interquartile mean with a stratified-bootstrap 95 % interval
(``torchrl_pqda.evaluation.aggregate``); with several tasks, a row ``all`` pools them (runs resampled within each task).

Writes under ``--out``: ``summary.md`` (the command and the tables), ``final.csv`` (the tables' numbers),
``curves.csv`` (per task, preset, mode and frame count over seeds), ``curves.png`` (mean over seeds with a band,
one thin line per seed) and ``runs.csv`` (every logged point of every run).
"""

from __future__ import annotations

import argparse
import csv
import sys
import textwrap
from pathlib import Path

import numpy as np

from torchrl_pqda.envs.looks import looks_for
from torchrl_pqda.evaluation.aggregate import DEFAULT_REPS, markdown_table, seed_scores, summarise
from torchrl_pqda.evaluation.sources import sources_table
from torchrl_pqda.runner.run_logs import (
    find_episode_files,
    read_episodes,
    read_eval_points,
)

STATS = ("seeds", "episodes", "mean", "std", "iqm", "ci_low", "ci_high")
BY = ("task", "mode", "preset")


def final_rows(scores: list[dict], reps: int) -> list[dict]:
    """Per task, mode and preset; with several tasks also ``task="all"`` (stratified over tasks)."""
    rows = summarise(scores, BY, reps=reps)
    tasks = sorted({s["task"] for s in scores})
    if len(tasks) > 1:
        rows += [{**r, "task": "all"} for r in summarise(scores, ("mode", "preset"), strata="task", reps=reps)]
    return rows


def last_points(points: list[dict]) -> list[dict]:
    """Each run's last logged eval per mode (its training-time final evaluation)."""
    last: dict[tuple, dict] = {}
    for p in points:
        key = (p["run"], p["mode"])
        if key not in last or p["frames"] >= last[key]["frames"]:
            last[key] = p
    return list(last.values())


def episodes_by_file(paths: list[str], preset: str | None) -> list[tuple[Path, list[dict]]]:
    """Each ``episodes.csv`` under ``paths`` with its records, in the order the paths are given."""
    files = dict.fromkeys(f for p in paths for f in find_episode_files([p]))
    return [(f, read_episodes(f, preset=preset)) for f in files]


def later_wins(by_file: list[tuple[Path, list[dict]]]) -> tuple[list[dict], list[str]]:
    """The records of each (task, preset, seed, mode) from the last file holding it, and a line per replacement."""
    def key(r: dict) -> tuple:
        return r["task"], r["preset"], r["train_seed"], r["mode"]

    owner = {key(r): f for f, records in by_file for r in records}
    replaced = sorted({f"{r['mode']}: {f} replaced by {owner[key(r)]}"
                       for f, records in by_file for r in records if owner[key(r)] != f})
    return [r for f, records in by_file for r in records if owner[key(r)] == f], replaced


def in_look_order(records: list[dict]) -> list[dict]:
    """The records in their modes' order among the registered looks (train, colours, videos, CVDMC, ...), so the
    tables' columns do not depend on which file came first; a mode no look registers goes after, as first met."""
    known = {name: i for i, name in enumerate(looks_for())}
    return sorted(records, key=lambda r: known.get(r["mode"], len(known)))


def tables(title: str, rows: list[dict], note: str) -> list[str]:
    return [f"## {title}", "", note, "", "Mean ± std over seeds (DMControl-GB's table):", "",
            markdown_table(rows), "", "Interquartile mean over seeds [95 % stratified-bootstrap interval]:", "",
            markdown_table(rows, "iqm"), ""]


def plot_curves(curves: list[dict], points: list[dict], path: Path, band: str, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = sorted({c["task"] for c in curves})
    modes = list(dict.fromkeys(c["mode"] for c in sorted(curves, key=lambda c: c["mode"] != "train")))
    presets = sorted({c["preset"] for c in curves})
    colours = dict(zip(presets, plt.rcParams["axes.prop_cycle"].by_key()["color"] * 10))
    fig, axes = plt.subplots(len(tasks), len(modes), figsize=(4.2 * len(modes), 3.2 * len(tasks)), squeeze=False)
    for (i, task), (j, mode) in ((a, b) for a in enumerate(tasks) for b in enumerate(modes)):
        ax = axes[i][j]
        for preset in presets:
            rows = sorted((c for c in curves if (c["task"], c["mode"], c["preset"]) == (task, mode, preset)),
                          key=lambda c: c["frames"])
            if not rows:
                continue
            x = np.array([c["frames"] for c in rows])
            mean = np.array([c["mean"] for c in rows])
            low, high = ((mean - [c["std"] for c in rows], mean + [c["std"] for c in rows]) if band == "std"
                         else ([c["ci_low"] for c in rows], [c["ci_high"] for c in rows]))
            seeds = max(c["seeds"] for c in rows)
            ax.plot(x, mean, color=colours[preset], label=f"{preset} ({seeds} seeds)")
            ax.fill_between(x, low, high, color=colours[preset], alpha=0.2, linewidth=0)
            for run in sorted({p["run"] for p in points if (p["task"], p["mode"], p["preset"]) == (task, mode, preset)}):
                xy = sorted((p["frames"], p["return"]) for p in points if p["run"] == run and p["mode"] == mode)
                ax.plot(*zip(*xy), color=colours[preset], alpha=0.35, linewidth=0.7)
        ax.set_title(f"{task}, {mode}", fontsize=9)
        ax.set_xlabel("environment frames")
        ax.set_ylabel("eval return")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    band_text = "mean ± std over seeds" if band == "std" else "IQM 95% stratified-bootstrap interval"
    legend = f"line: mean over seeds; band: {band_text}; thin: one seed"
    fig.suptitle(textwrap.fill(f"{title}  ({legend})".strip(), 70 * len(modes)), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_rows(rows: list[dict], path: Path, keys: tuple[str, ...]) -> None:
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(keys), extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def main(argv: list[str] | None = None) -> dict[str, list[dict]]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paths", nargs="+", help="run directories, folders of runs, episodes.csv files or their folders")
    p.add_argument("--out", default="results/sweeps/aggregate", help="output folder")
    p.add_argument("--preset", default=None, help="preset of episodes.csv rows without a preset column")
    p.add_argument("--reps", type=int, default=DEFAULT_REPS, help="bootstrap replicates of the final tables")
    p.add_argument("--curve-reps", type=int, default=2000, help="bootstrap replicates per learning-curve point")
    p.add_argument("--band", choices=["std", "ci"], default="std", help="curve band: mean ± std, or the IQM's CI")
    p.add_argument("--title", default="")
    p.add_argument("--later-wins", action="store_true",
                   help="a seed's mode in several episodes.csv files: take the last path's (else refused)")
    args = p.parse_args(argv)
    command = "python " + " ".join([Path(sys.argv[0]).as_posix() if argv is None else "recipes/aggregate.py",
                                    *(sys.argv[1:] if argv is None else argv)])
    missing = [x for x in args.paths if not Path(x).exists()]
    if missing:
        raise FileNotFoundError(f"no such path(s): {missing}")
    points = read_eval_points(args.paths)
    by_file = episodes_by_file(args.paths, args.preset)
    episodes, replaced = later_wins(by_file) if args.later_wins else ([r for _, rs in by_file for r in rs], [])
    episodes = in_look_order(episodes)
    sources: dict[tuple, set] = {}
    for r in episodes:
        sources.setdefault((r["task"], r["preset"], r["train_seed"], r["mode"]), set()).add(r.get("checkpoint"))
    clash = {k: v for k, v in sources.items() if len(v) > 1}
    if clash:  # two checkpoints of one seed would be averaged into one score
        raise ValueError(f"several checkpoints for one (task, preset, seed, mode): {clash}")
    if not points and not episodes:
        raise FileNotFoundError(f"no run logs (scalars/eval/return_<mode>.csv) nor episodes.csv under {args.paths}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"`{command}`", ""]
    final: list[dict] = []
    if episodes:
        rows = final_rows(seed_scores(episodes, BY), args.reps)
        final += [{"source": "episodes", **r} for r in rows]
        lines += tables("Final evaluation (`eval_cvdmc` episodes)", rows,
                        f"{len(episodes)} episodes; per seed the mean over its episodes, then over seeds.")
        sources = sources_table(episodes)  # which clips and colours each mode showed (episodes.csv columns)
        lines += ["Test sources of each mode:", "", sources, ""] if sources else []
        lines += ["Replaced by a later path (`--later-wins`):", "", *(f"- {r}" for r in replaced), ""] if replaced else []
    curves: list[dict] = []
    if points:
        last = last_points(points)
        rows = final_rows(seed_scores(last, BY, seed_key="seed"), args.reps)
        final += [{"source": "last_eval", **r, "episodes": ""} for r in rows]  # eval.episodes each, not counted
        frames = sorted({p["frames"] for p in last})
        lines += tables("Last training-time evaluation (csv logs)", rows,
                        f"{len({p['run'] for p in points})} runs, their last logged eval "
                        f"(at {', '.join(map(str, frames))} frames), each the mean over its `eval.episodes`.")
        curves = summarise(seed_scores(points, (*BY, "frames"), seed_key="seed"), (*BY, "frames"),
                           reps=args.curve_reps)
        curves.sort(key=lambda c: (c["task"], c["preset"], c["mode"], c["frames"]))
        for task in sorted({c["task"] for c in curves}):
            rows = sorted(({**c, "col": f"{c['preset']} {c['mode']}"} for c in curves if c["task"] == task),
                          key=lambda c: c["frames"])
            lines += [f"## Learning curve: {task} (mean ± std over seeds)", "",
                      markdown_table(rows, row_keys=("frames",), col_key="col"), ""]
        write_rows(curves, out / "curves.csv", (*BY, "frames", *(s for s in STATS if s != "episodes")))
        write_rows(points, out / "runs.csv", ("run", "task", "preset", "seed", "mode", "frames", "return"))
        plot_curves(curves, points, out / "curves.png", args.band, args.title)
    write_rows(final, out / "final.csv", ("source", *BY, *STATS))
    (out / "summary.md").write_text("\n".join(lines))
    print("\n".join(lines))
    print(f"wrote {', '.join(str(f) for f in sorted(out.iterdir()))}")
    return {"final": final, "curves": curves}


if __name__ == "__main__":
    main()
