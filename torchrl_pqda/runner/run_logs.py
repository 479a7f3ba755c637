"""Read what runs leave on disk: their eval learning curves, their config, and ``eval_cvdmc``'s episode files.

The recipe's ``csv`` logger (TorchRL's ``CSVLogger``) writes one file per scalar,
``<run_dir>/scalars/eval/return_<mode>.csv``, one ``frames,value`` line per evaluation. The recipe saves its
resolved config as ``<run_dir>/config.yaml`` (older runs: hydra's ``<run_dir>/hydra/.hydra/config.yaml``); the
preset, task and seed of a run are read from there. After each evaluation that finished, the recipe writes its
frames to ``<run_dir>/evaluated.json``: a run whose note reaches its budget is finished.
``recipes/eval_cvdmc.py`` writes per-episode returns to ``episodes.csv``
(:data:`~torchrl_pqda.evaluation.RECORD_FIELDS`).
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

from torchrl_pqda.runner.run_dir import temporary_name

__all__ = ["CONFIG_FILES", "EVALUATED", "find_config", "find_episode_files", "find_runs", "is_finished",
           "read_episodes", "read_eval_curves", "read_eval_points", "read_run_info", "read_scalars",
           "truncate_csv_logs"]

#: Where a run's config may be, relative to its ``run_dir``: the recipe's resolved copy, then hydra's own.
CONFIG_FILES = ("config.yaml", "hydra/.hydra/config.yaml", ".hydra/config.yaml")
#: The recipe's note of the frames of a run's last finished evaluation, in its ``run_dir``.
EVALUATED = "evaluated.json"


def read_scalars(run_dir: str | os.PathLike, group: str) -> dict[str, list[tuple[int, float]]]:
    """``{name: [(frames, value), ...]}`` of every ``run_dir/scalars/<group>/<name>.csv`` (``train``, ``eval``).

    Raises:
        ValueError: a line is not ``frames,value``.
    """
    scalars = {}
    for f in sorted((Path(run_dir) / "scalars" / group).glob("*.csv")):
        points = []
        for i, line in enumerate(f.read_text().split()):
            try:
                frames, value = line.split(",")
                points.append((int(float(frames)), float(value)))
            except ValueError:
                raise ValueError(f"{str(f)!r} line {i + 1}: expected 'frames,value', got {line!r}") from None
        scalars[f.stem] = points
    return scalars


def read_eval_curves(run_dir: str | os.PathLike) -> dict[str, list[tuple[int, float]]]:
    """``{mode: [(frames, return), ...]}`` from ``run_dir/scalars/eval/return_<mode>.csv``.

    Raises:
        FileNotFoundError: the run has no eval logs (not a csv-logged run, or it never evaluated).
    """
    curves = {name.removeprefix("return_"): points for name, points in read_scalars(run_dir, "eval").items()
              if name.startswith("return_")}
    if not curves:
        eval_dir = Path(run_dir) / "scalars" / "eval"
        raise FileNotFoundError(f"No eval logs (return_<mode>.csv) under {str(eval_dir)!r}: is it a csv-logged run?")
    return curves


def find_config(run_dir: str | os.PathLike) -> Path:
    """The first of :data:`CONFIG_FILES` under ``run_dir``: the run's saved config.

    Raises:
        FileNotFoundError: none of them exists.
    """
    run_dir = Path(run_dir)
    path = next((run_dir / c for c in CONFIG_FILES if (run_dir / c).is_file()), None)
    if path is None:
        raise FileNotFoundError(f"run {str(run_dir)!r} has no saved config (looked for {list(CONFIG_FILES)})")
    return path


def read_run_info(run_dir: str | os.PathLike) -> dict:
    """``{"run", "preset", "task", "seed"}`` of a run, from the config hydra saved beside its logs.

    Raises:
        FileNotFoundError: none of :data:`CONFIG_FILES` exists under ``run_dir``.
        KeyError: the config lacks ``preset`` (``algo.name`` before the schema), ``env.task`` or ``seed``.
    """
    from omegaconf import OmegaConf

    from torchrl_pqda.runner.config import preset_of

    path = find_config(run_dir)
    cfg = OmegaConf.load(path)
    info = {"run": str(run_dir)}
    for name, key in (("preset", "preset"), ("task", "env.task"), ("seed", "seed")):
        value = preset_of(cfg) if name == "preset" else OmegaConf.select(cfg, key, default=None)
        if value is None:
            raise KeyError(f"{str(path)!r} has no {key!r}: is it a config of recipes/pqda_sac.py?")
        info[name] = value
    return info


def is_finished(run_dir: str | os.PathLike) -> bool:
    """Whether the run's last finished evaluation (:data:`EVALUATED`) is at its budget's end (``collect.frames``):
    trained to the end, final evaluation logged.

    Raises:
        FileNotFoundError: none of :data:`CONFIG_FILES` exists under ``run_dir``.
    """
    from omegaconf import OmegaConf

    budget = OmegaConf.select(OmegaConf.load(find_config(run_dir)), "collect.frames", default=None)
    note = Path(run_dir) / EVALUATED
    if budget is None or not note.is_file():
        return False
    return json.loads(note.read_text())["frames"] >= budget


def find_runs(paths: list[str | os.PathLike]) -> list[Path]:
    """Run directories under ``paths`` (each a run dir or a folder of them, searched recursively), sorted.

    A run directory is one holding ``scalars/eval/return_<mode>.csv``.
    """
    runs = set()
    for p in map(Path, paths):
        for f in p.rglob("return_*.csv"):
            if f.parent.name == "eval" and f.parent.parent.name == "scalars":
                runs.add(f.parent.parent.parent)
    return sorted(runs)


def read_eval_points(paths: list[str | os.PathLike]) -> list[dict]:
    """Every logged eval point of every run under ``paths`` (:func:`find_runs`): one dict per point with the
    run's :func:`read_run_info` and its ``mode``, ``frames`` and ``return``.

    Raises:
        ValueError: two runs are the same task, preset and seed (their points would be averaged as one seed).
    """
    points, seen = [], {}
    for run_dir in find_runs(paths):
        info = read_run_info(run_dir)
        key = (info["task"], info["preset"], info["seed"])
        if key in seen:
            raise ValueError(f"runs {seen[key]!r} and {str(run_dir)!r} are both task, preset, seed {key}")
        seen[key] = str(run_dir)
        for mode, curve in read_eval_curves(run_dir).items():
            points += [{**info, "mode": mode, "frames": f, "return": r} for f, r in curve]
    return points


def find_episode_files(paths: list[str | os.PathLike]) -> list[Path]:
    """``episodes.csv`` files under ``paths`` (files given directly are kept), sorted."""
    found = set()
    for p in map(Path, paths):
        found.update([p] if p.is_file() else p.rglob("episodes.csv"))
    return sorted(found)


def read_episodes(path: str | os.PathLike, preset: str | None = None) -> list[dict]:
    """The records of an ``episodes.csv``, typed (seeds and lengths int, returns float).

    Args:
        path: the file.
        preset: the preset of records whose ``preset`` column is absent or empty (files written before the
            column existed); ``None``: such records raise.

    Raises:
        ValueError: a record has no preset and ``preset`` is ``None``, or a required column is missing.
    """
    path = Path(path)
    with path.open(newline="") as f:
        records = list(csv.DictReader(f))
    required = {"task", "mode", "train_seed", "return"}
    for i, r in enumerate(records):
        if not required <= set(r):
            raise ValueError(f"{str(path)!r}: columns {sorted(r)} lack {sorted(required - set(r))}")
        if not r.get("preset"):
            if preset is None:
                raise ValueError(f"{str(path)!r} row {i + 2} has no preset (a file from before the column "
                                 "existed): pass the preset it was evaluated with (--preset NAME)")
            r["preset"] = preset
        r["train_seed"], r["return"] = int(r["train_seed"]), float(r["return"])
        for k in ("env_seed", "episode", "length"):
            if r.get(k) not in (None, ""):
                r[k] = int(r[k])
    return records


def truncate_csv_logs(run_dir: str | os.PathLike, frames: int, evaluated: int) -> int:
    """Drop the CSV log lines a killed run wrote after the checkpoint a resume starts from; returns how many.

    The resumed run logs those steps again: ``scalars/eval/*.csv`` keep the lines up to ``evaluated`` (the last
    evaluation the checkpoint records as finished), every other ``scalars/**/*.csv`` the lines up to ``frames``.
    Each file is rewritten atomically (a temporary file renamed over it). Other logger backends are not touched.
    """
    dropped = 0
    for path in sorted((Path(run_dir) / "scalars").rglob("*.csv")):
        limit = evaluated if path.parent.name == "eval" else frames
        lines = path.read_text().splitlines()
        keep = [line for line in lines if _step(line) is None or _step(line) <= limit]
        if len(keep) < len(lines):
            dropped += len(lines) - len(keep)
            tmp = temporary_name(path)
            tmp.write_text("".join(f"{line}\n" for line in keep))
            tmp.replace(path)
    return dropped


def _step(line: str) -> float | None:
    try:
        return float(line.split(",", 1)[0])
    except ValueError:
        return None
