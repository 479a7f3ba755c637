"""What a run's config may be: checked in full before the first step, and against the stored one on resume.

- :func:`validate_config`: every field the recipe's loop reads, before anything is built: the schema's rule of
  each field (:mod:`torchrl_pqda.runner.config`), then the rules that span fields; a bad value raises a
  :class:`ConfigError` naming the field (and what it interpolates), the value and what is allowed.
- :func:`check_run_dir`: a new run refuses a ``run_dir`` that already holds one (its logs would be appended to),
  a resumed run needs its checkpoint.
- :func:`preflight`: what only the built objects can tell, also before the first step: every ``eval.looks``
  env builds (its colour and video sources load), and the sampling-time transforms run on a batch shaped like
  the env's (``augment.background`` loads).
- :func:`check_resume`: ``resume=true`` compares the stored config with the new one; a change of what defines
  the run raises naming each field, a change of :data:`SAFE_ON_RESUME` is logged (:func:`compare_runs` tells
  the two kinds apart).
- :func:`as_preset`: a run labelled with another preset that trains the same run (an export's ``--preset``).
"""

from __future__ import annotations

import importlib.util
import logging
import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from torchrl_pqda.runner.config import CONFIGS, checked_fields, compose, resume_safe_fields
from torchrl_pqda.runner.run_dir import LOCK

__all__ = ["SAFE_ON_RESUME", "ConfigError", "as_preset", "check_resume", "check_run_dir", "compare_runs", "preflight",
           "validate_config"]

log = logging.getLogger(__name__)

#: Fields (or ``section.`` groups) that may differ between a run and its resume, as the schema marks them
#: (:mod:`torchrl_pqda.runner.config`): the run's length, evaluation, logging, checkpointing, the buffer's
#: prefetch/scratch/capacity, threads, collection processes, device and the encoder's compute settings.
#: Every other difference (preset, task, seed, network shape, learning rates, batch size, ...) is refused.
SAFE_ON_RESUME = resume_safe_fields()


class ConfigError(ValueError):
    """A config field with a value the run cannot use (the message names the field and the allowed values)."""


def _flatten(cfg: Mapping, prefix: str = "") -> dict[str, Any]:
    out = {}
    for key, value in cfg.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            out.update(_flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


def _plain(cfg: Any, resolve: bool) -> dict:
    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(cfg, resolve=resolve)
    return dict(cfg)


class _Fields:
    """Reads fields of a config by dotted name; names a field with the one it interpolates (``${agent.x}``)."""

    def __init__(self, cfg: Any) -> None:
        self.values = _flatten(_plain(cfg, resolve=True))
        self.raw = _flatten(_plain(cfg, resolve=False))

    def name(self, field: str) -> str:
        """``field``, with what it is set from when the config interpolates it (``buffer.batch_size (=
        agent.batch_size)``, ``collect.frames (= pqda.mul:500000,${env.action_repeat})``)."""
        raw = self.raw.get(field)
        if not (isinstance(raw, str) and raw.startswith("${") and raw.endswith("}")):
            return field
        return f"{field} (= {raw[2:-1]})"

    def fail(self, field: str, expected: str) -> ConfigError:
        return ConfigError(f"{self.name(field)}={self.values.get(field)!r}: expected {expected}.")

    def get(self, field: str, default: Any = None) -> Any:
        return self.values.get(field, default)

    def check(self, field: str, rule) -> Any:
        value = self.values.get(field)
        if not rule.test(value):
            raise self.fail(field, rule.describe())
        return value


def validate_config(cfg: Any) -> None:
    """Check every field the recipe reads, before anything is built or run.

    Args:
        cfg: the recipe's config (a hydra ``DictConfig`` or a plain nested dict).

    Raises:
        ConfigError: the first bad field, named with its value and what is allowed.

    Every field with a rule in the schema (:func:`~torchrl_pqda.runner.config.checked_fields`) is checked,
    then the rules that span fields: the frames are whole agent steps, a batch fits the buffer, each
    ``eval.looks`` look exists for the task, the logger's package is installed, the background exists.

    Examples:
        >>> from torchrl_pqda.runner.config import compose
        >>> validate_config(compose("budget=smoke"))
        >>> validate_config(compose("budget=smoke", "collect.frames=150"))  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        torchrl_pqda.runner.config_checks.ConfigError: collect.frames=150 must be a multiple of env.action_repeat=8 ...
        >>> validate_config(compose("budget=smoke", "agent.lmbda=nan"))
        Traceback (most recent call last):
        ...
        torchrl_pqda.runner.config_checks.ConfigError: agent.lmbda=nan: expected a finite number in [0.0, inf).
    """
    from torchrl_pqda.envs.look_plugins import load_look_modules
    from torchrl_pqda.envs.looks import looks_for
    from torchrl_pqda.envs.tasks import task_family

    f = _Fields(cfg)
    for field, rule in checked_fields().items():
        f.check(field, rule)
    task, repeat, frames = f.get("env.task"), f.get("env.action_repeat"), f.get("collect.frames")
    if frames % repeat:
        low = frames // repeat * repeat
        raise ConfigError(
            f"{f.name('collect.frames')}={frames} must be a multiple of env.action_repeat={repeat} (frames are "
            f"counted in agent steps of {repeat} physics steps): use {low or repeat} or {low + repeat}."
        )
    capacity = min(f.get("buffer.capacity"), frames // repeat)  # transitions (factories.buffer_capacity)
    batch, sac_batch = f.get("buffer.batch_size"), f.get("agent.batch_size")
    if batch > capacity:
        raise ConfigError(
            f"{f.name('buffer.batch_size')}={batch} exceeds the buffer's capacity of {capacity} transitions "
            f"(buffer.capacity, capped at collect.frames / env.action_repeat): every batch would repeat some. "
            f"Pass collect.frames={batch * repeat} or more (and buffer.capacity >= {batch}), or a batch "
            f"of at most {capacity}."
        )
    if sac_batch is not None and sac_batch > batch:
        raise ConfigError(f"agent.batch_size={sac_batch} exceeds {f.name('buffer.batch_size')}={batch}: the SAC "
                          f"loss trains on the first agent.batch_size rows of each sampled batch.")
    try:
        load_look_modules(f.get("eval.look_modules") or [])
    except (ImportError, FileNotFoundError) as err:
        raise ConfigError(f"eval.look_modules={f.get('eval.look_modules')!r}: {err}") from err
    modes = f.get("eval.looks", [])
    if not isinstance(modes, (list, tuple)):
        raise f.fail("eval.looks", "a list of look names, e.g. [color_hard, video_hard]")
    valid = looks_for(task_family(task))
    for i, mode in enumerate(modes):
        if mode not in valid:
            raise ConfigError(f"eval.looks[{i}]={mode!r} is not a look of {task}; valid looks: {valid}.")
    backend = f.get("logger.backend")
    if backend != "csv" and importlib.util.find_spec(backend) is None:  # before the run folder is written
        raise ConfigError(f"logger.backend={backend!r} needs the {backend} package, which is not installed: "
                          f"pip install 'torchrl-pqda[{backend}]' (or pip install {backend}), or logger.backend=csv.")
    _check_background(f)


def _check_background(f: _Fields) -> None:
    """``augment.background``: ``skimage``, an existing folder or video file, or a ``_target_`` node."""
    node = {k.removeprefix("augment.background."): v for k, v in f.values.items()
            if k.startswith("augment.background.")}
    if node:
        if "_target_" not in node:
            raise ConfigError(f"augment.background={node!r}: a node needs a _target_ (a BackgroundSource factory).")
        return
    value = f.get("augment.background")
    if value is None or (isinstance(value, str) and value.lower() in ("skimage", "default")):
        return
    if not isinstance(value, str) or not Path(os.path.expanduser(value)).exists():
        raise f.fail("augment.background", "'skimage', an existing folder of images or videos, a video file, "
                                           "or a _target_ node")


def check_run_dir(run_dir: str | os.PathLike, resume: bool) -> None:
    """A new run needs an unused ``run_dir`` (its CSV logs would be appended to); a resumed one its checkpoint.

    Raises:
        ConfigError: ``resume=false`` and ``run_dir`` holds a run's files, or ``resume=true`` and it has no
            ``checkpoint.pt``.
    """
    run_dir = Path(run_dir)
    if resume:
        if not (run_dir / "checkpoint.pt").is_file():
            raise ConfigError(f"resume=true but run_dir={str(run_dir)!r} has no checkpoint.pt to resume from.")
        return
    ignored = ("hydra", ".hydra", LOCK)  # hydra's log of this start, this process's claim
    held = sorted(p.name for p in run_dir.iterdir() if p.name not in ignored) if run_dir.is_dir() else []
    if held:
        raise ConfigError(
            f"run_dir={str(run_dir)!r} already holds a run ({', '.join(held[:5])}): resume=true continues it; "
            "a new run needs another run_dir (or delete that folder). A new run there would append to its logs."
        )


def preflight(cfg: Any, env, replay_buffer, make_eval_env: Callable[[str, int], Any], checkpoint_bytes: int = 0) -> None:
    """What the built objects tell before the first step: every ``eval.looks`` env builds (sources included),
    the buffer's sampling-time transforms run on a batch of two zero transitions shaped like ``env``'s, and the
    disks hold the run at its peak (:mod:`torchrl_pqda.data.disk`; ``checkpoint_bytes``: the agent's checkpoint).

    Raises:
        ConfigError: naming ``eval.looks[i]`` or the augmentation fields, with the underlying error chained.
        OSError: too little free disk, with the numbers.
    """
    from torchrl_pqda.data.disk import check_disk_space, run_disk_needs, stored_row_bytes
    from torchrl_pqda.data.replay import select_stored

    f = _Fields(cfg)
    storage = replay_buffer.storage
    row_bytes = stored_row_bytes(storage, select_stored(env.fake_tensordict().reshape(-1)[:1]))
    needs = run_disk_needs(storage.max_size * row_bytes, checkpoint_bytes, getattr(storage, "scratch_dir", None),
                           f.get("run_dir"), save_buffer=bool(f.get("checkpoint.save_buffer", True)))
    check_disk_space(needs, what=f"{storage.max_size} buffer rows of {row_bytes} bytes in the scratch folder, "
                                 f"two buffer generations and the checkpoint in run_dir")
    seed = int(f.get("seed")) + int(f.get("eval.seed_offset", 0))
    for i, mode in enumerate(f.get("eval.looks", [])):
        try:
            make_eval_env(mode, seed).close()
        except Exception as err:
            sources = {k: v for k, v in f.values.items() if k.startswith("eval.") and ("dir" in k or "root" in k)}
            raise ConfigError(f"eval.looks[{i}]={mode!r} cannot be built with {sources}: "
                              f"{type(err).__name__}: {err}") from err
    transform = replay_buffer.transform
    if transform is None or not len(transform):
        return
    batch = select_stored(env.fake_tensordict().expand(2, *env.batch_size).clone())
    try:
        with batch.unlock_():
            transform(batch)
    except Exception as err:
        fields = {k: f.get(k) for k in ("augment.kind", "augment.background", "augment.shift", "mask.kind")}
        raise ConfigError(f"the sampling-time augmentations fail on a batch shaped like the env's ({fields}): "
                          f"{type(err).__name__}: {err}") from err


def check_resume(stored: Mapping, new: Any, *, source: str | os.PathLike = "the checkpoint") -> list[str]:
    """Compare a run's stored config with the one it resumes with.

    Args:
        stored: the config saved in the checkpoint.
        new: the config of the resumed run.
        source: the checkpoint's path, for the messages.

    Returns:
        The allowed differences, one ``"field: old -> new"`` line each (also logged).

    Raises:
        ConfigError: a field outside :data:`SAFE_ON_RESUME` differs; the message names every such field with
            both values.

    Examples:
        >>> check_resume({"seed": 0, "collect": {"frames": 96}}, {"seed": 0, "collect": {"frames": 160}})
        ['collect.frames: 96 -> 160']
        >>> check_resume({"seed": 0}, {"seed": 1})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        torchrl_pqda.runner.config_checks.ConfigError: resume=true refuses a different run: the checkpoint was ...
    """
    refused, allowed = compare_runs(stored, new)
    if refused:
        diffs = ", ".join(f"{k}={old!r}, now {k}={now!r}" for k, old, now in refused)
        raise ConfigError(
            f"resume=true refuses a different run: {source} was trained with {diffs}. These fields define the run; "
            "resume with the stored values or start a new run in another run_dir. Fields that may change on "
            f"resume: {', '.join(p.rstrip('.') + ('.*' if p.endswith('.') else '') for p in SAFE_ON_RESUME)}."
        )
    for line in allowed:
        log.warning("resume: changed since %s (allowed): %s", source, line)
    return allowed


def compare_runs(stored: Mapping, new: Any) -> tuple[list[tuple[str, Any, Any]], list[str]]:
    """Where two configs of a run differ: the fields that define the run, as ``(field, stored, new)``, and the
    differences of :data:`SAFE_ON_RESUME`, one ``"field: old -> new"`` line each (see :func:`check_resume`).

    Examples:
        >>> compare_runs({"seed": 0, "threads": 1}, {"seed": 1, "threads": 2})
        ([('seed', 0, 1)], ['threads: 1 -> 2'])
    """
    old, now = _from_before_the_schema(_flatten(_plain(stored, resolve=True))), _flatten(_plain(new, resolve=True))
    unused = _unused_nodes(old) & _unused_nodes(now)  # another preset's mask, augmentation or method node
    old = {k: v for k, v in old.items() if not k.startswith(tuple(unused))}
    now = {k: v for k, v in now.items() if not k.startswith(tuple(unused))}
    safe = [k for k in sorted(set(old) | set(now)) if k.startswith(SAFE_ON_RESUME) or k in SAFE_ON_RESUME]
    changed = sorted(k for k in set(old) & set(now) if not _same(old[k], now[k]) and k != "resume")
    refused = [(k, old[k], now[k]) for k in changed if k not in safe]
    allowed = [f"{k}: {old[k]!r} -> {now[k]!r}" for k in changed if k in safe]
    allowed += [f"{k}: not in the stored config, now {now[k]!r}" for k in sorted(set(now) - set(old))]
    allowed += [f"{k}: {old[k]!r}, no longer in the config" for k in sorted(set(old) - set(now))]
    return refused, allowed


def as_preset(cfg: Mapping, preset: str, *, source: str | os.PathLike = "the run") -> dict:
    """A stored run config labelled ``preset``, when that preset trains the same run: a run of another preset
    whose overrides make it this one's (``pqda`` with ``augment.motion=per_frame`` is a ``pqda_paper`` run).

    Args:
        cfg: the run's stored config (a checkpoint's ``"cfg"``).
        preset: a preset of ``configs/algo/``, composed for the run's task and seed with each budget of
            ``configs/budget/`` (a stored config does not name its budget): one that trains the run is enough.
        source: the run, for the message.

    Raises:
        ConfigError: the preset would train another run with every budget; the message names each field that
            differs from the closest budget's (fields of :data:`SAFE_ON_RESUME`, such as the length and the
            evaluation, may differ).
    """
    labelled = {**_plain(cfg, resolve=True), "preset": preset}
    closest = None
    for budget in sorted(p.stem for p in (CONFIGS / "budget").glob("*.yaml")):
        composed = compose(f"algo={preset}", f"task={cfg['env']['task']}", f"seed={cfg['seed']}", f"budget={budget}")
        refused, _ = compare_runs(labelled, composed)
        if not refused:
            return labelled
        if closest is None or len(refused) < len(closest[1]):
            closest = budget, refused
    budget, refused = closest
    diffs = ", ".join(f"{k}={old!r} where {preset} has {now!r}" for k, old, now in refused)
    raise ConfigError(f"{source} is not a {preset} run: it was trained with {diffs} (budget={budget}, the "
                      "closest).")


def _from_before_the_schema(flat: dict[str, Any]) -> dict[str, Any]:
    """A stored config of a run started before the schema, in its fields: its ``algo``/``budget``/``task``
    sections only fed the final keys (``algo.name`` is ``preset``), ``eval.modes`` is ``eval.looks``, and its
    ``agent.batch_size=None`` meant the whole buffer batch."""
    if "algo.name" not in flat:
        return flat
    out = {k: v for k, v in flat.items() if not k.startswith(("algo.", "budget.", "task.")) and k != "eval.modes"}
    out["eval.looks"] = flat.get("eval.modes", [])
    out["preset"] = flat["algo.name"]
    if out.get("agent.batch_size") is None:
        out["agent.batch_size"] = out.get("buffer.batch_size")
    return out


def _unused_nodes(flat: Mapping[str, Any]) -> set[str]:
    """The ``mask.kinds.<k>.``, ``augment.kinds.<k>.`` and ``method.kinds.<k>.`` prefixes the run does not pick
    (``mask.kind``, ``augment.kind``, ``method.kind``): their values do not define it."""
    unused = set()
    for section in ("mask", "augment", "method"):
        picked = flat.get(f"{section}.kind", "none")
        picked = set(picked) if isinstance(picked, (list, tuple)) else {picked}
        names = {k.split(".")[2] for k in flat if k.startswith(f"{section}.kinds.") and k.count(".") >= 3}
        unused |= {f"{section}.kinds.{n}." for n in names - picked}
    return unused


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b
