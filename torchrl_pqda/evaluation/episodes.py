"""Evaluation over the benchmark modes: per-episode returns, DMC-GB's summary, and the files a table is made from.

DMControl-GB's protocol (Hansen et al.): a deterministic policy (the actor's mean), test env seed = train seed +
42, returns averaged over episodes per seed first, then mean +- std over seeds. Each video mode walks its own
clip set in order, one clip per episode (100 episodes over DMC-GB's 100 ``video_hard`` clips show each once),
and every record names the sources its mode showed (:mod:`torchrl_pqda.evaluation.sources`).

- :func:`evaluate` runs one policy over a list of modes and returns one record (a dict) per episode.
- :func:`summarise` turns records into one row per ``(task, mode, preset)``: mean and std over seeds of the
  per-seed episode means (and, on request, the IQM with its bootstrap interval: :mod:`torchrl_pqda.evaluation.aggregate`).
- :func:`write_csv`, :func:`markdown_table` and :func:`bar_chart` write the results.
- :func:`mode_env_factory` builds the envs of :func:`evaluate` from a training config (as stored in a checkpoint).
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np
import torch
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_pqda.envs.looks import LOOKS
from torchrl_pqda.evaluation import aggregate
from torchrl_pqda.evaluation.sources import EvalSources

__all__ = [
    "RECORD_FIELDS",
    "TEST_SEED_OFFSET",
    "bar_chart",
    "evaluate",
    "markdown_table",
    "mode_env_factory",
    "summarise",
    "write_csv",
]

#: DMC-GB: the test env's seed is the train seed + 42.
TEST_SEED_OFFSET = 42
RECORD_FIELDS = ("checkpoint", "preset", "task", "train_seed", "env_seed", "mode", "episode", "return", "length",
                 "video_source", "color_source", "clip")

EnvFactory = Callable[[str, int], EnvBase]


def mode_env_factory(
    env_cfg: dict,
    *,
    sources: EvalSources | None = None,
    num_envs: int = 1,
    render_quality: str | None = None,
) -> EnvFactory:
    """``(mode, seed) -> env`` for :func:`evaluate`, with the training env's settings (task, stack, repeat, size).

    Args:
        env_cfg: the ``"env"`` section of a training config: ``task``, ``frame_stack``, ``action_repeat``,
            ``image_size`` and optionally ``render_quality`` / ``camera_id``.
        sources: the test data of the video and colour levels (a clip folder per video level, a colour file
            per colour level: :class:`~torchrl_pqda.evaluation.sources.EvalSources`); ``None``: the embedded defaults
            (held-out photographs, the seeded noise model).
        num_envs: parallel envs per mode (one episode each per rollout; they share one clip walk).
        render_quality: overrides the config's render quality (``"fast"`` for smoke runs only: not comparable).

    Examples:
        >>> make = mode_env_factory({"task": "cartpole-swingup", "frame_stack": 3, "action_repeat": 8,
        ...                          "image_size": 84, "render_quality": "fast"})
        >>> make("video_hard", 42).rollout(2)["pixels"].shape
        torch.Size([2, 9, 84, 84])
    """
    from torchrl_pqda.envs import make_env

    missing = {"task", "frame_stack", "image_size"} - set(env_cfg)
    if missing:
        raise KeyError(f"env config lacks {sorted(missing)} (got keys {sorted(env_cfg)})")
    sources = EvalSources() if sources is None else sources

    def make(mode: str, seed: int) -> EnvBase:
        # an unknown name goes on to make_env, which lists the task's looks
        look = sources.look(mode) if mode in LOOKS else mode
        return make_env(
            env_cfg["task"],
            seed=seed,
            frame_stack=env_cfg["frame_stack"],
            action_repeat=env_cfg.get("action_repeat"),
            image_size=env_cfg["image_size"],
            camera_id=env_cfg.get("camera_id"),
            render_quality=render_quality or env_cfg.get("render_quality", "standard"),
            num_envs=num_envs,
            look=look,
        )

    return make


@torch.no_grad()
def evaluate(
    policy: Callable,
    env_factory: EnvFactory,
    modes: Sequence[str],
    episodes: int,
    seed: int,
    *,
    checkpoint: str = "",
    preset: str = "",
    task: str = "",
    train_seed: int | None = None,
    sources: EvalSources | None = None,
    max_steps: int = 100_000,
    progress: Callable[[int], None] | None = None,
) -> list[dict]:
    """Runs ``policy`` deterministically for ``episodes`` episodes in each mode; one record per episode.

    Each mode gets its own env from ``env_factory(mode, seed)``, so every mode starts from the same initial
    states (the task's random state has the same seed) and only the look differs. A batched env (e.g.
    ``num_envs > 1``) runs one episode per worker at a time; dm_control episodes have a fixed length, so the
    workers finish together.

    Args:
        policy: a module reading ``"pixels"`` and writing ``"action"`` (run under
            ``ExplorationType.DETERMINISTIC``).
        env_factory: ``(mode, seed) -> env``, e.g. :func:`mode_env_factory`.
        modes: the modes to evaluate (names of :data:`~torchrl_pqda.envs.looks.LOOKS`).
        episodes: episodes per mode (DMC-GB's final evaluation: 100).
        seed: test env seed (DMC-GB: train seed + :data:`TEST_SEED_OFFSET`).
        checkpoint: a name stored in the records.
        preset: the training preset (``preset``) stored in the records.
        task: the task name stored in the records.
        train_seed: the training seed stored in the records (default ``seed - 42``).
        sources: the sources ``env_factory`` was given (:func:`mode_env_factory`), described in every record
            (``video_source``, ``color_source``; :meth:`~torchrl_pqda.evaluation.sources.EvalSources.describe`),
            with the index of the clip (or image) each episode of a video level showed (``clip``); ``None`` leaves
            those columns empty (unknown: the factory may be anything).
        max_steps: truncate episodes after this many agent steps (smoke runs only).
        progress: called with the number of episodes finished after each rollout (e.g. ``tqdm.update``).

    Returns:
        A list of dicts with :data:`RECORD_FIELDS` (``return`` is the undiscounted episode return).

    Examples:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_pqda.evaluation import evaluate, mode_env_factory
        >>> make = mode_env_factory({"task": "cartpole-swingup", "frame_stack": 3, "image_size": 84,
        ...                          "render_quality": "fast"})
        >>> policy = TensorDictModule(lambda p: torch.zeros(*p.shape[:-3], 1), ["pixels"], ["action"])
        >>> recs = evaluate(policy, make, ["train", "color_hard"], episodes=1, seed=42, max_steps=5)
        >>> [(r["mode"], r["length"]) for r in recs]
        [('train', 5), ('color_hard', 5)]
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    train_seed = seed - TEST_SEED_OFFSET if train_seed is None else train_seed
    records: list[dict] = []
    for mode in modes:
        env = env_factory(mode, seed)
        described = {"video_source": "", "color_source": ""} if sources is None else sources.describe(mode)
        clip_for = _clip_walk(sources, mode, seed)
        try:
            done_eps = 0
            while done_eps < episodes:
                with set_exploration_type(ExplorationType.DETERMINISTIC):
                    td = env.rollout(max_steps, policy, break_when_any_done=True)
                rewards = td["next", "reward"].squeeze(-1)  # [*batch, T]
                returns = rewards.sum(-1).reshape(-1).tolist()
                length = rewards.shape[-1]
                take = min(len(returns), episodes - done_eps)
                for r in returns[:take]:
                    records.append({
                        "checkpoint": checkpoint, "preset": preset, "task": task, "train_seed": train_seed,
                        "env_seed": seed, "mode": mode, "episode": done_eps, "return": float(r), "length": int(length),
                        **described, "clip": clip_for(done_eps) if clip_for else "",
                    })
                    done_eps += 1
                if progress is not None:
                    progress(take)
        finally:
            env.close()
    return records


def _clip_walk(sources: EvalSources | None, mode: str, seed: int) -> Callable[[int], int] | None:
    """``episode -> clip index`` of a video level's walk in the env seeded ``seed`` (the envs of a batched env
    share it: :meth:`~torchrl_pqda.envs.looks.Look.for_workers`); ``None`` for a mode that walks no clips."""
    if sources is None or mode not in LOOKS or getattr(LOOKS[mode], "video", None) is None:
        return None
    return getattr(sources.look(mode)(seed), "clip_for", None)


def summarise(records: Iterable[dict], reps: int = 0) -> list[dict]:
    """One row per ``(task, mode, preset)``: DMC-GB's mean +- std over seeds of the per-seed mean over episodes.

    ``std`` is the population standard deviation over seeds (0 with one seed). A record without ``preset``
    counts as preset ``""``.

    Args:
        records: per-episode records (:data:`RECORD_FIELDS`).
        reps: with ``reps > 0``, also the interquartile mean over seeds and its 95 % bootstrap interval
            (``iqm``, ``ci_low``, ``ci_high``; :func:`torchrl_pqda.evaluation.aggregate.summarise`).

    Examples:
        >>> recs = [{"task": "t", "mode": "m", "train_seed": s, "return": r}
        ...         for s, r in [(0, 100.0), (0, 200.0), (1, 300.0)]]
        >>> row = summarise(recs)[0]
        >>> row["mean"], row["std"], row["seeds"], row["episodes"]
        (225.0, 75.0, 2, 3)
    """
    by = ("task", "mode", "preset")
    scores = aggregate.seed_scores(({"preset": "", **r} for r in records), by)
    return aggregate.summarise(scores, by, reps=reps)


def write_csv(records: Sequence[dict], path: str | os.PathLike) -> Path:
    """Per-episode records as CSV (columns :data:`RECORD_FIELDS`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(RECORD_FIELDS), extrasaction="ignore")
        w.writeheader()
        w.writerows(records)
    return path


def markdown_table(rows: Sequence[dict]) -> str:
    """A markdown table: one line per task and preset, one column per mode, ``mean +- std`` (counts noted).

    Examples:
        >>> print(markdown_table([{"task": "t", "preset": "pqda", "mode": "train", "mean": 800.0, "std": 12.0,
        ...                        "seeds": 2, "episodes": 4}]))
        | task | preset | train |
        |---|---|---|
        | t | pqda | 800 ± 12 |
        <BLANKLINE>
        2 seed(s) x 2 episode(s) per mode; mean over episodes per seed, then mean ± std over seeds.
    """
    seeds = sorted({r["seeds"] for r in rows})
    eps = sorted({r["episodes"] // max(r["seeds"], 1) for r in rows})
    return aggregate.markdown_table(rows) + "\n\n" + (
        f"{'/'.join(map(str, seeds))} seed(s) x {'/'.join(map(str, eps))} episode(s) per mode; "
        "mean over episodes per seed, then mean ± std over seeds.")


def bar_chart(rows: Sequence[dict], path: str | os.PathLike, title: str = "") -> Path:
    """A grouped bar chart (one group per mode, one bar per task and preset, error bars = std over seeds) as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    modes = list(dict.fromkeys(r["mode"] for r in rows))

    def label(r: dict) -> str:
        return f"{r['task']} {r['preset']}" if r.get("preset") else r["task"]

    tasks = list(dict.fromkeys(map(label, rows)))
    cell = {(label(r), r["mode"]): r for r in rows}
    width = 0.8 / max(len(tasks), 1)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * len(modes) * math.sqrt(len(tasks))), 3.6))
    x = np.arange(len(modes))
    for i, t in enumerate(tasks):
        means = [cell[(t, m)]["mean"] if (t, m) in cell else np.nan for m in modes]
        stds = [cell[(t, m)]["std"] if (t, m) in cell else 0.0 for m in modes]
        ax.bar(x + (i - (len(tasks) - 1) / 2) * width, means, width, yerr=stds, capsize=2, label=t)
    ax.set_xticks(x, [m.replace("cvdmc_", "cvdmc\n").replace("_video", "\nvideo") for m in modes], fontsize=7)
    ax.set_ylabel("episode return")
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
