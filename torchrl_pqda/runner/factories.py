"""Factories that turn the recipe's config (``configs/config.yaml``) into TorchRL objects.

They live in the package, not in the recipe, so tests and users' own scripts build exactly what the recipe
builds. Each takes the full config (an OmegaConf ``DictConfig``, or a plain nested dict that is read as one).

The pluggable parts are hydra ``_target_`` nodes, built with ``hydra.utils.instantiate``: the mask transforms
under ``mask.kinds``, the augmentations under ``augment.kinds`` (``mask.kind`` picks one by name, ``augment.kind``
one or a list of names, applied in order), ``augment.background`` when it is a node, and what a method composes
into the agent under ``method.kinds`` (``method.kind``: a function ``agent -> ...`` that adds its views and
auxiliary terms, e.g. SODA's and SGQN's). A new augmentation is one more entry under ``augment.kinds``, in a
config file or on the command line::

    python recipes/pqda_sac.py '+augment.kinds.conv5={_target_:torchrl_pqda.transforms.RandomConv,kernel_size:5}' \\
        augment.kind=conv5
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import hashlib
import os
import shutil
from pathlib import Path
from typing import Any

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.envs import EnvBase, Transform

from torchrl_pqda.agents import PixelSAC, SACConfig
from torchrl_pqda.data.prefetch import SeededPrefetcher
from torchrl_pqda.data.replay import make_replay_buffer
from torchrl_pqda.envs import make_env
from torchrl_pqda.envs.tasks import episode_steps
from torchrl_pqda.keys import MASK, PIXELS, PIXELS_AUG, VIEWS
from torchrl_pqda.transforms.random_shift import RandomShift

__all__ = [
    "buffer_capacity",
    "compose_method",
    "make_agent",
    "make_augmentations",
    "make_buffer",
    "make_collector",
    "make_mask_factory",
    "make_prefetcher",
    "make_sampling_transforms",
    "make_train_env",
    "resolve_device",
    "run_scratch_dir",
]


def _as_config(cfg: Any) -> DictConfig:
    return cfg if isinstance(cfg, DictConfig) else OmegaConf.create(cfg)


def _pick(cfg: DictConfig, section: str) -> tuple[str, DictConfig | None]:
    """``<section>.kind`` and its node under ``<section>.kinds`` (``None`` for ``"none"``)."""
    kind = OmegaConf.select(cfg, f"{section}.kind", default="none")
    if kind in (None, "none"):
        return "none", None
    kinds = OmegaConf.select(cfg, f"{section}.kinds", default=None) or {}
    if kind not in kinds:
        raise ValueError(f"{section}.kind must be 'none' or one of {sorted(kinds)} ({section}.kinds), got {kind!r}.")
    return kind, kinds[kind]


def _augment_kinds(cfg: DictConfig) -> list[tuple[str, DictConfig]]:
    """``augment.kind`` (a name, a list of names, or ``"none"``) and each one's node under ``augment.kinds``."""
    kind = OmegaConf.select(cfg, "augment.kind", default="none")
    names = [] if kind in (None, "none") else [kind] if isinstance(kind, str) else list(kind)
    kinds = OmegaConf.select(cfg, "augment.kinds", default=None) or {}
    for name in names:
        if name not in kinds:
            raise ValueError(f"augment.kind must be 'none' or one of {sorted(kinds)} (augment.kinds), or a list of "
                             f"them; got {name!r}.")
    return [(name, kinds[name]) for name in names]


def resolve_device(name: str) -> torch.device:
    """``"auto"`` is CUDA when available, else CPU; anything else is passed to ``torch.device``."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def make_mask_factory(cfg: Any):
    """A factory of the collection-time mask transform (one instance per env worker), or ``None``.

    The node ``mask.kinds[mask.kind]`` is instantiated as a partial (hydra ``_partial_``): each call builds a
    transform with its own background model.
    """
    _kind, node = _pick(_as_config(cfg), "mask")
    return None if node is None else instantiate(node, _partial_=True)


def make_train_env(cfg: Any, *, seed: int | None = None) -> EnvBase:
    """The training env of the config, with the config's collection-time mask transform."""
    env_cfg = cfg["env"]
    kwargs = {
        "frame_stack": env_cfg["frame_stack"],
        "action_repeat": env_cfg["action_repeat"],
        "image_size": env_cfg["image_size"],
        "render_quality": env_cfg["render_quality"],
        "mask": make_mask_factory(cfg),
    }
    return make_env(env_cfg["task"], cfg["seed"] if seed is None else seed, **kwargs)


#: Worker ``i`` of a multi-process collector seeds its env with ``seed + WORKER_SEED_STRIDE * i``: far apart, so
#: the workers of seed 0 never replay the envs of seed 1's (as ``seed + i`` would).
WORKER_SEED_STRIDE = 10_000


def make_collector(
    cfg: Any,
    policy,
    *,
    total_frames: int,
    init_random_frames: int = 0,
    env: EnvBase | None = None,
    device: torch.device | str | None = None,
) -> Collector | MultiSyncCollector:
    """The recipe's collector: one process (``collect.workers=1``) or ``collect.workers`` processes.

    With one worker, a TorchRL ``Collector`` over ``env`` (the config's training env when ``None``). With ``N``
    workers, a ``MultiSyncCollector`` whose worker ``i`` builds its own training env (seed ``seed +``
    :data:`WORKER_SEED_STRIDE` ``* i``) in its own process, so each worker's mask transform keeps its own
    background model and the renders run in parallel; each batch stacks the workers' steps as ``[N, T]``
    (worker-major, TorchRL's ``cat_results="stack"``), and ``("collector", "traj_ids")`` numbers the trajectories
    across workers (TorchRL's shared trajectory pool), so no two workers' steps share an id. The policy's weights
    reach the workers through ``update_policy_weights_()`` (TorchRL's shared-memory scheme).

    Args:
        cfg: the recipe's config (``collect.workers`` and ``collect.frames_per_batch``: agent steps per batch
            and worker).
        policy: the collection policy.
        total_frames: agent steps to collect in all (TorchRL's frames are agent steps).
        init_random_frames: agent steps of uniform random actions first.
        env: the env of the single-process collector (ignored with several workers, closed if given).
        device: the policy's device.

    Examples:
        >>> from omegaconf import OmegaConf
        >>> from torchrl.modules import RandomPolicy
        >>> from torchrl_pqda.runner.factories import make_collector, make_train_env
        >>> cfg = OmegaConf.create({"seed": 0, "collect": {"workers": 1, "frames_per_batch": 2}, "mask": {},
        ...     "env": {"task": "cartpole-swingup", "frame_stack": 3, "action_repeat": 8, "image_size": 32,
        ...             "render_quality": "fast"}})
        >>> env = make_train_env(cfg)
        >>> collector = make_collector(cfg, RandomPolicy(env.action_spec), total_frames=4, env=env)
        >>> [batch["collector", "traj_ids"].tolist() for batch in collector]
        [[0, 0], [0, 0]]
        >>> collector.shutdown()
    """
    cfg = _as_config(cfg)
    workers = int(OmegaConf.select(cfg, "collect.workers", default=1))
    per_worker = int(cfg.collect.frames_per_batch)
    if workers < 1 or per_worker < 1:
        raise ValueError(f"collect.workers and collect.frames_per_batch must be >= 1, got {workers} and {per_worker}.")
    common = {"total_frames": total_frames, "init_random_frames": init_random_frames, "device": device,
              "auto_register_policy_transforms": False}  # the policy is stateless: no env-side transform
    if workers == 1:
        return Collector(env if env is not None else make_train_env(cfg), policy, frames_per_batch=per_worker,
                         **common)
    if env is not None:
        env.close()
    plain = OmegaConf.to_container(cfg, resolve=True)  # pickles into the workers without hydra's resolvers
    make = [functools.partial(make_train_env, plain, seed=int(cfg.seed) + WORKER_SEED_STRIDE * i)
            for i in range(workers)]
    return MultiSyncCollector(make, policy, frames_per_batch=per_worker * workers, cat_results="stack", **common)


def make_augmentations(cfg: Any) -> list[tuple[str, Transform]]:
    """The augmentations ``augment.kinds[k]`` for each ``k`` of ``augment.kind``, in order, by name.

    The ``i``-th gets ``seed=<seed> + 4 + i`` unless its node sets ``seed``. One that reads the mask needs
    ``mask.kind``.
    """
    cfg = _as_config(cfg)
    out = []
    for i, (kind, node) in enumerate(_augment_kinds(cfg)):
        overrides = {} if "seed" in node else {"seed": int(cfg.seed) + 4 + i}
        transform = instantiate(node, **overrides)
        if not isinstance(transform, Transform):
            raise TypeError(f"augment.kinds.{kind} built a {type(transform).__name__}, expected a torchrl Transform.")
        if MASK in transform.in_keys and _pick(cfg, "mask")[1] is None:
            raise ValueError(f"augment.kind={kind!r} reads the foreground {MASK!r}; set mask.kind to 'gmm' or 'gt'.")
        out.append((kind, transform))
    return out


def make_sampling_transforms(cfg: Any) -> list[Transform]:
    """The replay-buffer transforms of the config, in order: shifts, then the augmented view.

    The random shift of ``"pixels"`` also shifts ``"mask"`` with the same offsets (one instance), so the
    augmentation that follows sees aligned masks; ``("next", "pixels")`` gets its own shift (DrQ). The
    augmentations named in ``augment.on_stored`` run first instead, on the stored (unshifted) frames.
    """
    cfg = _as_config(cfg)
    seed = int(cfg.seed)
    stored = set(OmegaConf.select(cfg, "augment.on_stored", default=[]))
    augmentations = make_augmentations(cfg)
    transforms: list[Transform] = [t for kind, t in augmentations if kind in stored]
    if OmegaConf.select(cfg, "augment.shift", default=False):
        has_mask = _pick(cfg, "mask")[1] is not None
        transforms.append(RandomShift([PIXELS, MASK] if has_mask else [PIXELS], seed=seed + 1))
        transforms.append(RandomShift([("next", PIXELS)], seed=seed + 2))
    return transforms + [t for kind, t in augmentations if kind not in stored]


def buffer_capacity(cfg: Any) -> int:
    """Rows of the replay buffer: ``buffer.capacity`` transitions, capped at those the run collects
    (``collect.frames / action_repeat``), plus one row per episode for its first frame.

    ``LazyMemmapStorage`` allocates its whole capacity at the first write, so a buffer is never sized past the
    run: with ``buffer.capacity`` at least the run's agent steps (DMControl-GB: ``capacity = train_steps``),
    no transition is ever dropped.
    """
    repeat = int(cfg["env"]["action_repeat"])
    transitions = max(1, min(int(cfg["buffer"]["capacity"]), -(-int(cfg["collect"]["frames"]) // repeat)))
    return transitions + -(-transitions // episode_steps(cfg["env"]["task"], repeat)) + 1


def run_scratch_dir(cfg: Any) -> str | None:
    """The run's own memmap folder under ``buffer.scratch_dir`` (``None`` without one), owned by this process.

    ``<buffer.scratch_dir>/<run_dir name>-<hash of the absolute run_dir>``: runs sharing a scratch folder get one
    subfolder each, and a resumed run gets its own again. What a killed run of the same ``run_dir`` left there is
    removed first (its checkpoint holds the buffer), and the subfolder (then the scratch folder, if empty) is
    removed when the process exits.
    """
    root = cfg["buffer"].get("scratch_dir")
    if root is None:
        return None
    run_dir = Path(str(cfg.get("run_dir", "run"))).absolute()
    digest = hashlib.sha1(str(run_dir).encode()).hexdigest()[:8]
    folder = Path(os.path.expanduser(str(root))) / f"{run_dir.name}-{digest}"
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    atexit.register(_remove_scratch, folder)
    return str(folder)


def _remove_scratch(folder: Path) -> None:
    shutil.rmtree(folder, ignore_errors=True)
    with contextlib.suppress(OSError):  # the scratch folder too, once no other run uses it
        folder.parent.rmdir()


def make_buffer(cfg: Any, scratch_dir: str | None = None):
    """The replay buffer of the config (frames stored once) with its sampling-time transforms, without
    prefetching (the loop's :func:`make_prefetcher` prefetches reproducibly).

    Its memmap files go to ``scratch_dir``, or to the run's own subfolder of ``buffer.scratch_dir``
    (:func:`run_scratch_dir`).
    """
    cfg = _as_config(cfg)
    has_mask = _pick(cfg, "mask")[1] is not None
    return make_replay_buffer(
        buffer_capacity(cfg),
        cfg.buffer.batch_size,
        frame_keys=[PIXELS, MASK] if has_mask else [PIXELS],
        frame_stack=cfg.env.frame_stack,
        scratch_dir=scratch_dir or run_scratch_dir(cfg),
        existsok=True,
        transforms=make_sampling_transforms(cfg),
    )


def make_prefetcher(cfg: Any, replay_buffer) -> SeededPrefetcher:
    """The batch stream of the loop: ``buffer.prefetch`` batches ahead, indices seeded from ``seed + 3``."""
    return SeededPrefetcher(replay_buffer, depth=int(cfg["buffer"].get("prefetch") or 0), seed=int(cfg["seed"]) + 3)


def compose_method(agent: PixelSAC, cfg: Any) -> PixelSAC:
    """Run ``method.kinds[method.kind]`` (a function ``agent -> ...``) on ``agent``: its views and auxiliary terms.

    Called by :func:`make_agent`, and by :func:`~torchrl_pqda.runner.checkpoint.load_agent` with a checkpoint's
    config, so a checkpoint rebuilds into the agent that wrote it.
    """
    cfg = _as_config(cfg)
    _, node = _pick(cfg, "method")
    if node is not None:
        instantiate(node, _partial_=True)(agent)
    return agent


def make_agent(cfg: Any, env: EnvBase, device: torch.device | str = "cpu") -> PixelSAC:
    """The agent of the config, sized from the env's specs, with its method's parts (:func:`compose_method`).

    With a consistency term it encodes the augmented view ``agent.aug_view`` (``pixels_aug``, written at
    sampling, or a view a method writes in the update, e.g. SGQN's ``pixels_masked``). The top-level
    ``precision`` (``fp32`` | ``bf16`` | ``auto``) sets its encoder's compute precision, which the update, the
    collection policy and evaluation all run.
    """
    cfg = _as_config(cfg)
    agent_cfg = OmegaConf.to_container(cfg.agent, resolve=True)
    aug_view = agent_cfg.pop("aug_view", PIXELS_AUG)
    views = {PIXELS: VIEWS[PIXELS]}
    if agent_cfg.get("consistency", "none") != "none":
        if aug_view == PIXELS_AUG and not _augment_kinds(cfg):
            raise ValueError(
                f"agent.consistency={agent_cfg['consistency']!r} needs an augmented view; set augment.kind."
            )
        views[aug_view] = VIEWS[PIXELS_AUG]
    pixels_shape = env.observation_spec[PIXELS].shape
    agent = PixelSAC(
        env.action_spec_unbatched,
        in_channels=pixels_shape[-3],
        image_size=pixels_shape[-1],
        config=SACConfig(**agent_cfg, views=views, precision=OmegaConf.select(cfg, "precision", default="fp32")),
    )
    return compose_method(agent, cfg).to(device)
