"""The recipe's config schema: every field's type, default, allowed values and resume rule, in one place.

:class:`TrainConfig` is registered in hydra's ConfigStore as ``schema`` (:func:`register_configs`);
``configs/config.yaml`` starts from it and adds the registries of mask, augmentation and method nodes
(``*.kinds``), then the groups set final keys over it (``# @package _global_``):

- ``configs/task/<task>.yaml``: ``env.task``, ``env.action_repeat`` and the task's SMG prior;
- ``configs/algo/<preset>.yaml``: ``preset`` and what the method changes from plain SAC (``mask.kind``,
  ``augment.*``, ``agent.consistency``, ...);
- ``configs/budget/<budget>.yaml``: the run's length, periods, batch and network size (the fields whose default
  here is ``???``).

A field's metadata holds its rule (``check``: :func:`at_least`, :func:`within`, :func:`one_of`), which
:func:`~torchrl_pqda.runner.config_checks.validate_config` applies to every field, and whether it may change
when a run resumes (``resume_safe``; a section whose ``RESUME_SAFE`` is true may change as a whole). The agent's
section is :class:`~torchrl_pqda.agents.SACConfig` itself, with the recipe's defaults (:data:`AGENT_DEFAULTS`).
"""

import copy
import dataclasses
import math
import types
import typing
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from torchrl_pqda.agents import SACConfig

__all__ = ["AGENT_DEFAULTS", "CONFIGS", "AgentConfig", "Check", "TrainConfig", "at_least", "checked_fields",
           "compose", "one_of", "preset_of", "register_configs", "resume_safe_fields", "within"]

#: the repository's config folder (``configs/``, beside the package)
CONFIGS = Path(__file__).resolve().parents[2] / "configs"


@dataclass(frozen=True)
class Check:
    """A rule on one field's value: ``test(value)`` is true for an allowed value, ``expected`` says which."""

    test: Callable[[Any], bool]
    expected: str | Callable[[], str]

    def describe(self) -> str:
        return self.expected() if callable(self.expected) else self.expected


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def at_least(minimum: int, *, optional: bool = False) -> Check:
    """An integer >= ``minimum`` (or ``None`` with ``optional``)."""
    return Check(lambda v: (v is None and optional) or (_integer(v) and v >= minimum),
                 f"an integer >= {minimum}" + (" or null" if optional else ""))


def within(low: float, high: float = math.inf, *, low_open: bool = False, optional: bool = False) -> Check:
    """A finite number in ``[low, high]`` (``(low, high]`` with ``low_open``; or ``None`` with ``optional``)."""

    def test(v: Any) -> bool:
        if v is None:
            return optional
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            return False
        return (v > low if low_open else v >= low) and v <= high

    interval = f"{'(' if low_open else '['}{float(low)}, {high}{']' if math.isfinite(high) else ')'}"
    return Check(test, f"a finite number in {interval}" + (" or null" if optional else ""))


def one_of(values: tuple | Callable[[], tuple]) -> Check:
    """One of ``values`` (a tuple, or a function returning it: the lists that live in other modules are read
    when a config is checked, not when this module is imported)."""
    read = values if callable(values) else lambda: values
    return Check(lambda v: v in read(), lambda: f"one of {list(read())}")


def setting(default: Any = MISSING, check: Check | None = None, *, resume_safe: bool = False) -> Any:
    """A schema field: its default (``???``: a group sets it), its rule and whether a resume may change it."""
    meta = {"check": check, "resume_safe": resume_safe}
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return field(default=default, metadata=meta)


def _tasks() -> tuple:
    from torchrl_pqda.envs.tasks import TASKS

    return tuple(TASKS)


def _motions() -> tuple:
    from torchrl_pqda.data.background_source import MOTIONS

    return (None, *MOTIONS)


def _precisions() -> tuple:
    from torchrl_pqda.precision import PRECISIONS

    return tuple(PRECISIONS)


@dataclass
class EnvConfig:
    task: str = setting(check=one_of(_tasks))  # dm_control "domain-task" (configs/task/)
    action_repeat: int = setting(check=at_least(1))  # physics steps per agent step (DMC-GB: cartpole 8, finger 2, else 4)
    frame_stack: int = setting(3, at_least(1))  # stacked frames (CatFrames)
    image_size: int = setting(84, at_least(1))  # rendered height and width
    render_quality: str = setting(check=one_of(("standard", "fast")))  # standard (the benchmark's look) | fast


#: the recipe's agent defaults where they differ from :class:`SACConfig`'s
AGENT_DEFAULTS = {"channels_last": True}  # NHWC conv layout for the encoder (faster on CPU, fp32 and bf16)

#: the rules of the agent's fields; ``Literal`` fields of :class:`SACConfig` get ``one_of`` their values
_AGENT_CHECKS = {
    **{name: within(0.0, low_open=True) for name in ("actor_lr", "critic_lr", "alpha_lr", "init_temperature")},
    "gamma": within(0.0, 1.0),
    **{name: within(0.0, 1.0, low_open=True) for name in ("critic_tau", "encoder_tau")},
    "lmbda": within(0.0),
    **{name: at_least(1) for name in ("encoder_layers", "num_filters", "feature_dim", "hidden_dim",
                                      "actor_update_freq", "target_update_freq")},
    "batch_size": at_least(1, optional=True),
}
#: the agent's compute settings, which a resume may change
_AGENT_RESUME_SAFE = ("channels_last", "compile")
#: fields of :class:`SACConfig` the recipe sets elsewhere (``views`` from the method, ``precision`` top-level)
_AGENT_SET_ELSEWHERE = ("views", "precision")


def _omegaconf_type(annotation: Any) -> tuple[Any, tuple | None]:
    """The type OmegaConf can hold for a :class:`SACConfig` annotation, and the values of a ``Literal``."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Literal:
        return str, args
    if origin in (typing.Union, types.UnionType) and type(None) in args:
        inner, choices = _omegaconf_type(next(a for a in args if a is not type(None)))
        return inner | None, choices
    if origin is tuple:
        return list[args[0]], None
    return annotation, None


def _agent_fields() -> list[tuple[str, Any, Any]]:
    hints = typing.get_type_hints(SACConfig)
    out = []
    for f in dataclasses.fields(SACConfig):
        if f.name in _AGENT_SET_ELSEWHERE:
            continue
        kind, choices = _omegaconf_type(hints[f.name])
        default = AGENT_DEFAULTS.get(f.name, f.default)
        if isinstance(default, tuple):
            default = list(default)
        check = _AGENT_CHECKS.get(f.name) or (one_of(choices) if choices else None)
        out.append((f.name, kind, setting(default, check, resume_safe=f.name in _AGENT_RESUME_SAFE)))
    out.append(("aug_view", str, setting("pixels_aug")))  # frames the consistency term reads
    return out


#: :class:`SACConfig`'s fields (less ``views`` and ``precision``) with the recipe's defaults, plus ``aug_view``:
#: the frames the consistency term reads (``pixels_aug`` written at sampling; ``pixels_masked``, SGQN's, and
#: ``pixels_smg``, SMG's, written in the update).
AgentConfig = dataclasses.make_dataclass("AgentConfig", _agent_fields())
AgentConfig.__module__ = __name__
AgentConfig.__doc__ = ("The recipe's agent section: SACConfig's fields with the recipe's defaults "
                       "(AGENT_DEFAULTS) and aug_view, the frames the consistency term reads.")


@dataclass
class BufferConfig:
    capacity: int = setting(check=at_least(1), resume_safe=True)  # transitions kept (capped at the run's)
    batch_size: int = setting("${agent.batch_size}", at_least(1))  # transitions sampled per update (SODA: twice SAC's)
    scratch_dir: str | None = setting("${run_dir}/buffer_scratch", resume_safe=True)  # memmap folder on disk
    prefetch: int | None = setting(2, at_least(0, optional=True), resume_safe=True)  # batches sampled ahead


@dataclass
class CollectConfig:
    frames: int = setting(check=at_least(1), resume_safe=True)  # env frames in total: agent steps x action repeat
    seed_frames: int = setting(check=at_least(0))  # frames of uniform random actions before the first update
    burst_updates: int = setting(check=at_least(0))  # updates at once when the seed frames are in (DMC-GB: 1000)
    frames_per_batch: int = setting(1, at_least(1))  # agent steps per collector batch and worker
    workers: int = setting(1, at_least(1), resume_safe=True)  # env processes (MultiSyncCollector); 1: this one
    utd: float = setting(1.0, within(0.0))  # updates per agent step after the seed frames (DMC-GB: 1)


@dataclass
class MaskConfig:
    kind: str = "none"  # none, or a key of mask.kinds: the mask computed at collection and stored in the buffer
    method: str = setting("colour_change", one_of(("colour_change", "colour", "mog2")))  # GMMMaskTransform method
    report_every: int = setting(5, at_least(0))  # every N evals: mask/iou, mask/fraction, mask/examples; 0: off
    report_steps: int = setting(200, at_least(1))  # agent steps of that rollout (its mask model starts fresh)
    kinds: dict[str, Any] = setting({})  # collection-time mask transforms (configs/config.yaml)


@dataclass
class AugmentConfig:
    shift: bool = False  # DrQ random shift (pad 4) of pixels (+mask) and next pixels at sampling
    kind: Any = "none"  # none, a key of augment.kinds, or a list of keys (applied in order)
    background: Any = "skimage"  # skimage, a folder of images / videos, a video file, or a _target_ node
    pool_size: int = setting(512, at_least(1))  # background images/frames decoded into the in-memory pool
    motion: str | None = setting(None, one_of(_motions))  # static | per_frame | pan | video; null: video for clips
    overlay_alpha: float = setting(0.5, within(0.0, 1.0))  # RandomOverlay mixing weight (SVEA/SODA)
    on_stored: list[str] = setting(["shift", "shifted"])  # augmentations that read the stored frames (before the shift)
    kinds: dict[str, Any] = setting({})  # sampling-time augmentations (configs/config.yaml)


@dataclass
class MethodConfig:
    kind: str = "none"  # none, or a key of method.kinds: what a method composes into the agent
    kinds: dict[str, Any] = setting({})  # functions agent -> ... adding views and auxiliary terms (configs/config.yaml)


@dataclass
class EvalConfig:
    RESUME_SAFE: ClassVar[bool] = True
    every_frames: int = setting(check=at_least(1))  # evaluate every N environment frames
    episodes: int = setting(check=at_least(1))  # episodes per evaluation (deterministic policy)
    seed_offset: int = 42  # eval env seed = seed + 42 (DMC-GB)
    looks: list[str] = setting([])  # test looks evaluated each time (e.g. [video_hard, color_hard])
    look_modules: list[str] = setting([])  # look files / modules to import first (torchrl_pqda/envs/look_plugins.py)
    dmcgb_root: str | None = None  # DMC-GB data root: video_easy/, video_hard/, color_{easy,hard}.pt; null: embedded
    video_easy_dir: str | None = None  # clip folder of video_easy (overrides <dmcgb_root>/video_easy)
    video_hard_dir: str | None = None  # clip folder of video_hard (overrides <dmcgb_root>/video_hard)
    color_dir: str | None = None  # folder with color_easy.pt / color_hard.pt (overrides the root)
    distracting_cs_dir: str | None = None  # clip folder of the distracting_cs looks (DAVIS 2017's JPEGImages/480p)
    save_video: bool = False  # write an mp4 of the first eval episode
    probe_steps: int | None = setting(100, at_least(0, optional=True))  # invariance probe rollout steps; 0: off
    probe_rollouts: int = setting(1, at_least(1))  # probe rollouts, on consecutive env seeds (clips); logged: their mean


@dataclass
class LoggerConfig:
    RESUME_SAFE: ClassVar[bool] = True
    backend: str = setting("csv", one_of(("csv", "tensorboard", "wandb")))  # wandb: offline unless WANDB_MODE is set
    project: str = "torchrl-pqda"  # wandb project (each run is named after run_dir, grouped as <preset>-<task>)
    log_every: int = setting(100, at_least(1))  # log update metrics every N updates


@dataclass
class CheckpointConfig:
    RESUME_SAFE: ClassVar[bool] = True
    every_frames: int = setting(check=at_least(1))  # save checkpoint + replay buffer every N frames
    save_buffer: bool = True  # include the replay buffer (needed to resume exactly; large on disk)


@dataclass
class ChecksConfig:
    RESUME_SAFE: ClassVar[bool] = True
    max_abs_loss: float | None = setting(1e8, within(0.0, low_open=True, optional=True))  # diverged past it; null: off


@dataclass
class TrainConfig:
    """The recipe's config (``python recipes/pqda_sac.py --cfg job`` prints it composed)."""

    preset: str = MISSING  # the algo group's choice (configs/algo/<preset>.yaml); names runs and published policies
    seed: int = setting(0, at_least(0))  # train seed; the eval env uses seed + eval.seed_offset
    device: str = setting("auto", resume_safe=True)  # auto (cuda if available), cpu, cuda, cuda:1, ...
    precision: str = setting("auto", one_of(_precisions), resume_safe=True)  # fp32 | bf16 | auto: the encoder's
    threads: int | None = setting(1, at_least(1, optional=True), resume_safe=True)  # torch CPU threads; null: 1/core
    run_dir: str = setting("runs/${preset}-${env.task}-s${seed}", resume_safe=True)  # logs, checkpoint and buffer
    resume: Any = setting(False, one_of((False, True, "auto")), resume_safe=True)  # continue run_dir's run; auto: if any
    env: EnvConfig = field(default_factory=EnvConfig)
    agent: AgentConfig = field(default_factory=AgentConfig)
    buffer: BufferConfig = field(default_factory=BufferConfig)
    collect: CollectConfig = field(default_factory=CollectConfig)
    mask: MaskConfig = field(default_factory=MaskConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    method: MethodConfig = field(default_factory=MethodConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    checkpoint: CheckpointConfig = field(default_factory=CheckpointConfig)
    checks: ChecksConfig = field(default_factory=ChecksConfig)


def _walk(schema: type, prefix: str = "") -> Iterator[tuple[str, dataclasses.Field, bool]]:
    """``(dotted name, field, resume_safe)`` of every leaf field of ``schema``."""
    section_safe = getattr(schema, "RESUME_SAFE", False)
    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        kind = hints.get(f.name)
        if dataclasses.is_dataclass(kind):
            yield from _walk(kind, f"{prefix}{f.name}.")
        else:
            yield f"{prefix}{f.name}", f, section_safe or f.metadata.get("resume_safe", False)


def checked_fields() -> dict[str, Check]:
    """Every field with a rule: dotted name -> :class:`Check`."""
    return {name: f.metadata["check"] for name, f, _ in _walk(TrainConfig) if f.metadata.get("check")}


def resume_safe_fields() -> tuple[str, ...]:
    """The fields a resumed run may change (``section.`` for a whole section), read from the schema."""
    out, sections = [], set()
    for name, _, safe in _walk(TrainConfig):
        section = name.rpartition(".")[0]
        if section and getattr(_section_type(section), "RESUME_SAFE", False):
            sections.add(f"{section}.")
        elif safe:
            out.append(name)
    return (*sorted(sections), *out)


def _section_type(section: str) -> type:
    return typing.get_type_hints(TrainConfig)[section]


def _product(*factors: Any) -> int:
    return math.prod(int(f) for f in factors)


def register_configs() -> None:
    """Register :class:`TrainConfig` in hydra's ConfigStore as ``schema`` (``configs/config.yaml`` starts from
    it) and the ``${pqda.mul:a,b}`` resolver (``a * b``: budget=paper gives DMC-GB's schedule in agent steps,
    the recipe counts frames). Call it before composing; calling it again does nothing more."""
    ConfigStore.instance().store(name="schema", node=TrainConfig)
    if not OmegaConf.has_resolver("pqda.mul"):
        OmegaConf.register_new_resolver("pqda.mul", _product)


def compose(*overrides: str, configs: str | Path = CONFIGS, return_hydra_config: bool = False) -> DictConfig:
    """The recipe's config with command-line style ``overrides`` (``"algo=sac"``, ``"collect.frames=96"``),
    composed as ``python recipes/pqda_sac.py`` would, outside a hydra app (tests, notebooks, scripts).

    Examples:
        >>> cfg = compose("algo=soda", "budget=paper", "task=walker-walk")
        >>> cfg.preset, cfg.collect.frames, cfg.agent.batch_size, cfg.buffer.batch_size
        ('soda', 2000000, 128, 256)
    """
    register_configs()
    with initialize_config_dir(str(Path(configs).resolve()), version_base="1.3"):
        return hydra_compose("config", overrides=list(overrides), return_hydra_config=return_hydra_config)


def preset_of(cfg: Any) -> str | None:
    """The preset a stored run config was trained with: ``preset``, or ``algo.name`` in configs saved before
    the schema (their presets set an ``algo`` section)."""
    preset = cfg.get("preset")
    return preset if preset is not None else (cfg.get("algo") or {}).get("name")
