"""Results over seeds: DMControl-GB's mean ± std and rliable's interquartile mean with a bootstrap interval.

Two conventions side by side, both over *per-seed scores* (one number per run: its mean over evaluation episodes,
or the value of its learning curve at some frame count):

- **DMControl-GB** (Hansen et al.): the mean over episodes per seed first, then mean ± std over seeds.
- **rliable** (Agarwal et al., *Deep RL at the Edge of the Statistical Precipice*, NeurIPS 2021): the
  interquartile mean (IQM) of the pooled runs x tasks scores, i.e. the mean of their middle 50 % (rliable's
  ``metrics.aggregate_iqm``, ``scipy.stats.trim_mean(scores, 0.25, axis=None)``), with a 95 % percentile
  interval from the *stratified* bootstrap (rliable's ``library.StratifiedBootstrap`` +
  ``get_interval_estimates``): each replicate resamples, with replacement, the runs of each task separately,
  so every task keeps its weight.

Scores of different tasks are pooled as they are: DMControl returns share one scale (0-1000), so no
normalisation is applied (rliable normalises Atari scores, whose scales differ per game).

Nothing here imports an environment: it reads numbers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

import numpy as np

__all__ = ["iqm", "markdown_table", "seed_scores", "stratified_bootstrap_ci", "summarise"]

#: rliable's default number of bootstrap replicates (``get_interval_estimates(reps=50000)``).
DEFAULT_REPS = 50_000


def iqm(scores: np.ndarray | Sequence[float], axis: int | None = None) -> np.ndarray | float:
    """Interquartile mean: the mean of the middle 50 % of ``scores`` (25 % cut at each end).

    Cuts ``int(0.25 * n)`` values at each end, as ``scipy.stats.trim_mean(scores, 0.25)`` (rliable's
    ``aggregate_iqm``) does; with fewer than 4 values nothing is cut and it is the mean.

    Args:
        scores: any shape; with ``axis=None`` all values are pooled (runs x tasks in rliable's layout).
        axis: the axis to reduce (``-1``: one IQM per row, as the bootstrap uses it).

    Examples:
        >>> iqm([[1, 2], [2, 2], [1, 1], [2, 1]])  # rliable's metrics_test
        1.5
        >>> iqm([0, 1, 2, 3, 4, 5, 6, 100])  # the outliers 0, 1 and 6, 100 are cut
        3.5
    """
    x = np.asarray(scores, dtype=np.float64)
    if axis is None:
        x, axis = x.reshape(-1), -1
    n = x.shape[axis]
    if n == 0:
        raise ValueError("iqm of no scores: got an empty array")
    cut = int(0.25 * n)
    middle = np.take(np.sort(x, axis=axis), np.arange(cut, n - cut), axis=axis)
    out = middle.mean(axis=axis)
    return float(out) if out.ndim == 0 else out


def _as_strata(scores) -> list[np.ndarray]:
    """Per-task 1-D arrays of run scores, from rliable's ``[runs, tasks]`` matrix or a list (ragged allowed)."""
    if isinstance(scores, np.ndarray) and scores.ndim == 2:
        strata = [scores[:, t] for t in range(scores.shape[1])]
    elif isinstance(scores, np.ndarray) and scores.ndim == 1:
        strata = [scores]
    else:
        strata = [np.asarray(s, dtype=np.float64).reshape(-1) for s in scores]
    if not strata or any(s.size == 0 for s in strata):
        raise ValueError(f"every task needs at least one run score, got {[s.size for s in strata]} runs per task")
    return [np.asarray(s, dtype=np.float64) for s in strata]


def stratified_bootstrap_ci(
    scores: np.ndarray | Sequence[Sequence[float]],
    statistic: Callable[..., np.ndarray] = iqm,
    *,
    reps: int = DEFAULT_REPS,
    size: float = 0.95,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile interval of ``statistic`` under the stratified bootstrap (rliable's default method).

    Each replicate draws, for every task separately, as many runs as that task has, with replacement, pools the
    draws and applies ``statistic``; the interval is the ``(1 - size) / 2`` and ``(1 + size) / 2`` percentiles of
    the ``reps`` replicates (``np.percentile``'s linear interpolation).

    Args:
        scores: ``[runs, tasks]`` (rliable's layout), a 1-D array of one task's runs, or a list of per-task
            run scores (tasks may have different numbers of runs).
        statistic: ``statistic(x, axis=-1)`` on ``[reps, pooled]`` returns one value per replicate
            (:func:`iqm`, or e.g. ``np.mean``).
        reps: bootstrap replicates (rliable's default 50000).
        size: coverage of the interval.
        seed: seed of the resampling (the interval is reproducible).

    Returns:
        ``(low, high)``.

    Examples:
        >>> lo, hi = stratified_bootstrap_ci([[100.0, 300.0], [200.0, 500.0], [300.0, 400.0]], reps=2000)
        >>> bool(lo <= iqm([[100.0, 300.0], [200.0, 500.0], [300.0, 400.0]]) <= hi)
        True
        >>> stratified_bootstrap_ci([[7.0]] * 3, reps=100)  # no spread, no interval
        (7.0, 7.0)
    """
    if not 0 < size < 1:
        raise ValueError(f"size (the interval's coverage) must be in (0, 1), got {size}")
    if reps < 1:
        raise ValueError(f"reps must be >= 1, got {reps}")
    strata = _as_strata(scores)
    rng = np.random.default_rng(seed)
    pooled = sum(s.size for s in strata)
    chunk = max(1, 4_000_000 // pooled)  # keep each [chunk, pooled] draw to ~32 MB
    stats = []
    for start in range(0, reps, chunk):
        n = min(chunk, reps - start)
        draw = np.concatenate([s[rng.integers(0, s.size, size=(n, s.size))] for s in strata], axis=1)
        stats.append(np.asarray(statistic(draw, axis=-1), dtype=np.float64))
    low, high = np.percentile(np.concatenate(stats), [50 * (1 - size), 50 * (1 + size)])
    return float(low), float(high)


def seed_scores(
    records: Iterable[dict],
    by: Sequence[str] = ("task", "mode", "preset"),
    *,
    seed_key: str = "train_seed",
    value_key: str = "return",
) -> list[dict]:
    """One row per group and seed: the mean of ``value_key`` over the seed's records (DMC-GB's first step).

    Args:
        records: per-episode dicts (e.g. :data:`~torchrl_pqda.evaluation.RECORD_FIELDS` rows).
        by: the keys that define a group; a record lacking one raises.
        seed_key: the key naming the run (its training seed).
        value_key: the key holding the score.

    Returns:
        Dicts with the ``by`` keys, ``seed``, ``score`` (the mean) and ``episodes`` (how many records).

    Examples:
        >>> recs = [{"task": "t", "mode": "m", "preset": "p", "train_seed": s, "return": r}
        ...         for s, r in [(0, 100.0), (0, 300.0), (1, 400.0)]]
        >>> [(row["seed"], row["score"], row["episodes"]) for row in seed_scores(recs)]
        [(0, 200.0, 2), (1, 400.0, 1)]
    """
    groups: dict[tuple, dict] = {}
    for r in records:
        missing = [k for k in (*by, seed_key, value_key) if k not in r]
        if missing:
            raise KeyError(f"record lacks {missing} (has {sorted(r)}); group keys {list(by)}")
        groups.setdefault(tuple(r[k] for k in by), {}).setdefault(r[seed_key], []).append(float(r[value_key]))
    return [
        {**dict(zip(by, key)), "seed": seed, "score": float(np.mean(values)), "episodes": len(values)}
        for key, per_seed in groups.items() for seed, values in per_seed.items()
    ]


def summarise(
    scores: Iterable[dict],
    by: Sequence[str] = ("task", "mode", "preset"),
    *,
    strata: str | None = None,
    reps: int = DEFAULT_REPS,
    size: float = 0.95,
    seed: int = 0,
) -> list[dict]:
    """One row per group of per-seed scores: mean ± std over seeds, IQM and its stratified-bootstrap interval.

    Args:
        scores: rows of :func:`seed_scores` (the ``by`` keys, ``score``, optionally ``episodes``).
        by: the keys of a row (e.g. ``("task", "mode", "preset")``, or ``("mode", "preset")`` over tasks).
        strata: the key whose values are the bootstrap's strata (``"task"`` when ``by`` pools several tasks);
            ``None``: one stratum per group (a plain bootstrap over seeds).
        reps: bootstrap replicates; ``0`` skips the interval (``iqm``, ``ci_low``, ``ci_high`` are not written).
        size: coverage of the interval.
        seed: seed of the resampling.

    Returns:
        Dicts with the ``by`` keys and ``seeds`` (runs in the group), ``episodes`` (summed), ``mean`` (the mean
        over strata of the per-stratum mean over seeds: rliable's ``aggregate_mean``; the plain mean over seeds
        with one stratum), ``std`` (population std over seeds, as DMC-GB's tables; NaN when strata pool several
        tasks), and with ``reps > 0``: ``iqm``, ``ci_low``, ``ci_high``.

    Examples:
        >>> scores = [{"task": "t", "mode": "m", "preset": "p", "seed": s, "score": v}
        ...           for s, v in enumerate([100.0, 200.0, 300.0, 400.0])]
        >>> row = summarise(scores, reps=1000)[0]
        >>> row["mean"], round(row["std"], 1), row["iqm"], row["seeds"]
        (250.0, 111.8, 250.0, 4)
    """
    groups: dict[tuple, dict] = {}
    for r in scores:
        stratum = r[strata] if strata is not None else None
        groups.setdefault(tuple(r[k] for k in by), {}).setdefault(stratum, []).append(r)
    rows = []
    for key, by_stratum in groups.items():
        values = [np.array([r["score"] for r in rs], dtype=np.float64) for rs in by_stratum.values()]
        row = {
            **dict(zip(by, key)),
            "seeds": sum(v.size for v in values),
            "episodes": sum(int(r.get("episodes", 1)) for rs in by_stratum.values() for r in rs),
            "mean": float(np.mean([v.mean() for v in values])),
            "std": float(values[0].std()) if len(values) == 1 else float("nan"),
        }
        if reps:
            row["iqm"] = iqm(np.concatenate(values))
            row["ci_low"], row["ci_high"] = stratified_bootstrap_ci(values, reps=reps, size=size, seed=seed)
        rows.append(row)
    return rows


def _cell(row: dict | None, stat: str) -> str:
    if row is None:
        return "-"
    if row.get("seeds") == 1:  # no spread and no interval over one seed: say so instead of "± 0" and "[x, x]"
        return f"{row['mean']:.0f} (1 seed)"
    if stat == "iqm":
        return f"{row['iqm']:.0f} [{row['ci_low']:.0f}, {row['ci_high']:.0f}]"
    return f"{row['mean']:.0f}" if np.isnan(row["std"]) else f"{row['mean']:.0f} ± {row['std']:.0f}"


def markdown_table(rows: Sequence[dict], stat: str = "mean_std", *, row_keys: Sequence[str] = ("task", "preset"),
                   col_key: str = "mode") -> str:
    """A markdown table of :func:`summarise` rows: one line per ``row_keys`` value, one column per ``col_key``.

    Args:
        rows: rows of :func:`summarise` (keys absent from a row read as empty).
        stat: ``"mean_std"`` (``mean ± std``, DMC-GB's table) or ``"iqm"`` (``IQM [low, high]``); a row of one
            seed (``seeds == 1``) reads ``mean (1 seed)`` in both.
        row_keys: the keys naming a line (columns of their own at the left).
        col_key: the key whose values are the columns.

    Examples:
        >>> rows = [{"task": "t", "preset": "pqda", "mode": "train", "mean": 800.0, "std": 12.0,
        ...          "iqm": 805.0, "ci_low": 790.0, "ci_high": 815.0}]
        >>> print(markdown_table(rows))
        | task | preset | train |
        |---|---|---|
        | t | pqda | 800 ± 12 |
        >>> print(markdown_table(rows, "iqm").splitlines()[-1])
        | t | pqda | 805 [790, 815] |
    """
    if stat not in ("mean_std", "iqm"):
        raise ValueError(f"stat must be 'mean_std' or 'iqm', got {stat!r}")
    cols = list(dict.fromkeys(r[col_key] for r in rows))
    lines_keys = list(dict.fromkeys(tuple(r.get(k, "") for k in row_keys) for r in rows))
    cell = {(tuple(r.get(k, "") for k in row_keys), r[col_key]): r for r in rows}
    lines = ["| " + " | ".join([*row_keys, *map(str, cols)]) + " |", "|---" * (len(row_keys) + len(cols)) + "|"]
    for key in lines_keys:
        lines.append("| " + " | ".join([*map(str, key), *(_cell(cell.get((key, c)), stat) for c in cols)]) + " |")
    return "\n".join(lines)
