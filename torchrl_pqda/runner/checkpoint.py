"""Every checkpoint and resume read and write: agent checkpoints (what evaluation loads) and run checkpoints.

- **Agent checkpoint** (:func:`save_agent_checkpoint`, :func:`load_agent`, :func:`load_policy`): one torch file
  with the training config, the agent's hyper-parameters, its action bounds and input shape (so the agent is
  rebuilt without an env), and its full state: modules, target networks, temperature and every optimiser of
  :attr:`~torchrl_pqda.agents.PixelSAC.optimizers` by name.
- **Run checkpoint** (:func:`save_run`, :func:`load_run`): an agent checkpoint at ``run_dir/checkpoint.pt`` with
  the loop's counters and every RNG state a resumed run draws from (torch, numpy, python, CUDA, the
  generators of the buffer's sampling-time transforms, the prefetcher's batch position), beside the replay
  buffer of the same generation at ``run_dir/buffer-<generation>/`` (its ``dumps``). The pair changes
  atomically: see :func:`save_run`. It records the git commit of the code that wrote it (``"code"``).
- **Exported policy** (:func:`~torchrl_pqda.policy_export.export_policy` writes it; :func:`load_policy` reads it
  as it reads a checkpoint): the config, action bounds and input shape of an agent checkpoint, with the weights
  of its policy alone (``"policy"``, encoder and actor) in place of ``"agent"``.
"""

from __future__ import annotations

import json
import random
import shutil
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from tensordict.nn import TensorDictModule
from torchrl.data import Bounded

from torchrl_pqda.agents.pixel_sac import LEGACY_CONFIG, PixelSAC, SACConfig
from torchrl_pqda.data.integrity import file_digests, verify_files
from torchrl_pqda.data.prefetch import sampling_generators
from torchrl_pqda.precision import Precision
from torchrl_pqda.runner.code_version import code_version
from torchrl_pqda.runner.counters import RunCounters
from torchrl_pqda.runner.run_dir import temporary_name
from torchrl_pqda.runner.run_logs import EVALUATED

__all__ = [
    "build_agent",
    "is_exported_policy",
    "load_agent",
    "load_policy",
    "load_run",
    "read_checkpoint",
    "record_evaluation",
    "rng_state",
    "sampling_generators",
    "save_agent_checkpoint",
    "save_run",
    "set_rng_state",
    "spec_from_bounds",
]

CHECKPOINT = "checkpoint.pt"
BUFFER = "buffer"  # the buffer folder of checkpoints written before generations (still read)
BUFFER_PREFIX = "buffer-"  # run_dir/buffer-<generation>/: the buffer of checkpoint generation <generation>
GENERATION_FILE = "generation.json"  # inside a buffer folder: the generation it belongs to
#: what every agent checkpoint holds (:func:`save_agent_checkpoint`)
CHECKPOINT_KEYS = ("cfg", "sac_config", "action_low", "action_high", "in_channels", "image_size", "agent")
POLICY_FORMAT = "torchrl_pqda.policy"  # the "format" of an exported policy file
#: what every exported policy holds: what rebuilds the policy, its weights, and the weights it leaves out
POLICY_KEYS = (*CHECKPOINT_KEYS[:-1], "format", "version", "policy", "dropped")


# ------------------------------------------------------------------------------------------- agent checkpoints
def spec_from_bounds(low: Sequence[float], high: Sequence[float]) -> Bounded:
    """A float32 bounded action spec from its bounds (what a checkpoint stores instead of the env).

    Examples:
        >>> spec_from_bounds([-1.0, 0.0], [1.0, 2.0]).shape
        torch.Size([2])
    """
    low_t, high_t = torch.as_tensor(low, dtype=torch.float32), torch.as_tensor(high, dtype=torch.float32)
    return Bounded(low_t, high_t, shape=low_t.shape, dtype=torch.float32)


def agent_state(agent: PixelSAC) -> dict:
    """Modules (targets and temperature included) and every optimiser's state: everything needed to resume."""
    return {"modules": agent.state_dict(), **{name: o.state_dict() for name, o in agent.optimizers.items()}}


def load_agent_state(agent: PixelSAC, state: dict) -> None:
    """Restore what :func:`agent_state` returned into ``agent`` (an agent built with the same config)."""
    missing = sorted(set(agent.optimizers) - set(state))
    if missing:
        raise KeyError(f"the checkpoint holds no state for the agent's optimisers {missing} (it has {sorted(state)})")
    agent.load_state_dict(state["modules"])
    for name, optim in agent.optimizers.items():
        optim.load_state_dict(state[name])


def save_agent_checkpoint(path: str | Path, agent: PixelSAC, cfg: dict, extra: dict | None = None) -> None:
    """Save an agent with what :func:`load_agent` needs to rebuild it (config, action bounds, channels)."""
    spec = agent.action_spec
    torch.save(
        {
            "cfg": cfg,
            "sac_config": asdict(agent.config),
            "action_low": spec.space.low.tolist(),
            "action_high": spec.space.high.tolist(),
            "in_channels": agent.in_channels,
            "image_size": cfg["env"]["image_size"],
            "agent": agent_state(agent),
            **(extra or {}),
        },
        path,
    )


def read_checkpoint(path: str | Path, map_location: torch.device | str = "cpu") -> dict:
    """The contents of an agent or run checkpoint, with errors that name the file.

    Raises:
        FileNotFoundError: no such file.
        ValueError: the file is empty, truncated or not a torch file, or a torch file that is not a checkpoint
            of this package (the message names the path and what is missing).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"No checkpoint at {str(path)!r}.")
    if path.stat().st_size == 0:
        raise ValueError(f"checkpoint {str(path)!r} is empty (0 bytes): a save was interrupted, or not a checkpoint.")
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=False)
    except Exception as err:  # torch raises RuntimeError, EOFError, UnpicklingError, ... by the way a file is bad
        raise ValueError(f"checkpoint {str(path)!r} cannot be read ({type(err).__name__}: {err}); it is truncated, "
                         "corrupted or not a torch file.") from err
    if is_exported_policy(ckpt):
        missing = [k for k in POLICY_KEYS if k not in ckpt]
        if missing:
            raise ValueError(f"{str(path)!r} is an exported policy file but lacks {missing}: truncated or damaged.")
        return ckpt
    missing = [k for k in CHECKPOINT_KEYS if not isinstance(ckpt, dict) or k not in ckpt]
    if missing:
        raise ValueError(f"{str(path)!r} is a torch file but not a checkpoint of recipes/pqda_sac.py "
                         f"(save_agent_checkpoint) nor an exported policy: it lacks {missing}.")
    return ckpt


def is_exported_policy(ckpt: object) -> bool:
    """Whether what :func:`read_checkpoint` read is an exported policy (encoder and actor only)."""
    return isinstance(ckpt, dict) and ckpt.get("format") == POLICY_FORMAT


def build_agent(ckpt: dict, device: torch.device | str = "cpu", precision: Precision | None = None) -> PixelSAC:
    """A freshly initialised :class:`~torchrl_pqda.agents.PixelSAC` of the shape a checkpoint (or an exported
    policy) describes, on ``device``; the method's parts (SODA, SGQN, ...) are not composed."""
    return PixelSAC(
        spec_from_bounds(ckpt["action_low"], ckpt["action_high"]),
        in_channels=ckpt["in_channels"],
        image_size=ckpt["image_size"],
        # fields the checkpoint lacks (it predates them): what it was trained with
        config=SACConfig(**{**LEGACY_CONFIG, **ckpt["sac_config"], **({"precision": precision} if precision else {})}),
    ).to(device)


def load_agent(
    path: str | Path, device: torch.device | str = "cpu", precision: Precision | None = None
) -> tuple[PixelSAC, dict, dict]:
    """Rebuild a :class:`~torchrl_pqda.agents.PixelSAC` from a checkpoint; returns ``(agent, cfg, checkpoint)``.

    ``precision`` overrides the encoder precision the agent trained with (``None`` keeps it; ``auto`` is
    resolved on this machine either way).
    """
    from torchrl_pqda.runner.factories import compose_method

    ckpt = read_checkpoint(path, map_location=device)
    if is_exported_policy(ckpt):
        raise ValueError(f"{str(path)!r} is an exported policy (encoder and actor only): it rebuilds the policy "
                         "(load_policy, recipes/eval_cvdmc.py), not the agent; resume or fine-tune from the run's "
                         "checkpoint.pt.")
    agent = compose_method(build_agent(ckpt, precision=precision), ckpt["cfg"]).to(device)  # SODA's, SGQN's parts
    load_agent_state(agent, ckpt["agent"])
    return agent, ckpt["cfg"], ckpt


def load_policy(
    path: str | Path, device: torch.device | str = "cpu", precision: Precision | None = None
) -> tuple[TensorDictModule, dict]:
    """The policy (``"pixels"`` -> ``"action"``) and training config stored in a recipe checkpoint or an exported
    policy file (:func:`~torchrl_pqda.policy_export.export_policy`).

    Run it under ``set_exploration_type(ExplorationType.DETERMINISTIC)`` for the mean action. ``precision``: as
    for :func:`load_agent`. An exported policy's weights (bf16, fp16 or fp32) are cast to the policy's own dtypes.

    Raises:
        ValueError: an exported policy's weights do not fit the policy its config builds (names the keys).
    """
    ckpt = read_checkpoint(path, map_location=device)
    if not is_exported_policy(ckpt):
        agent, cfg, _ = load_agent(path, device, precision)
        return agent.policy.eval(), cfg
    policy = build_agent(ckpt, device, precision).policy
    result = policy.load_state_dict(ckpt["policy"], strict=False)  # copies cast bf16 weights up
    if result.unexpected_keys or set(result.missing_keys) != set(ckpt["dropped"]):
        raise ValueError(f"exported policy {str(path)!r} does not fit the policy its config builds: unexpected "
                         f"{result.unexpected_keys}, missing {sorted(set(result.missing_keys) - set(ckpt['dropped']))}"
                         f" (left out on export, never read: {ckpt['dropped']}).")
    return policy.eval(), ckpt["cfg"]


# ------------------------------------------------------------------------------------------------- RNG states
def rng_state() -> dict:
    """The global RNG states: torch's, numpy's, python's and (when there is one) CUDA's."""
    return {
        "torch": torch.get_rng_state(),
        "numpy": np.random.get_state(),
        "python": random.getstate(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else None,
    }


def set_rng_state(state: dict) -> None:
    """Restore what :func:`rng_state` returned."""
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    if state.get("cuda") is not None and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])




# --------------------------------------------------------------------------------------------- run checkpoints
def _generation_of(name: str) -> int | None:
    stem = name.split(".", 1)[0]  # buffer-<g>, buffer-<g>.tmp (older runs), buffer-<g>.<pid>.tmp
    if not stem.startswith(BUFFER_PREFIX) or not stem[len(BUFFER_PREFIX):].isdigit():
        return None
    return int(stem[len(BUFFER_PREFIX):])


def _buffer_folders(run_dir: Path) -> list[Path]:
    """Every buffer folder under ``run_dir``: ``buffer-<g>[.<pid>].tmp``, ``buffer-<g>`` and the older layout's
    ``buffer[.tmp]``."""
    if not run_dir.is_dir():
        return []
    return [p for p in run_dir.iterdir() if p.is_dir() and (_generation_of(p.name) is not None
                                                              or p.name in (BUFFER, f"{BUFFER}.tmp"))]


def _remove_buffers_except(run_dir: Path, keep: str | None) -> None:
    for folder in _buffer_folders(run_dir):
        if folder.name != keep:
            shutil.rmtree(folder, ignore_errors=True)


def save_run(run_dir: Path, agent: PixelSAC, cfg: dict, counters: RunCounters, replay_buffer=None, *,
             prefetcher=None) -> Path:
    """Checkpoint a run: agent (+ optimisers, targets, alpha), counters, RNG states and the replay buffer.

    RNG states are torch's, numpy's, python's and those of the buffer's augmentation transforms; with a
    ``prefetcher`` (:class:`~torchrl_pqda.data.SeededPrefetcher`), its position in the batch stream too.

    A checkpoint and its buffer form one *generation* ``g``, saved in three steps, each atomic, so that a kill
    at any instant leaves a complete pair:

    1. the buffer is dumped to ``run_dir/buffer-<g>.<pid>.tmp/`` with a ``generation.json``, then renamed
       ``buffer-<g>/``;
    2. ``checkpoint.pt.<pid>.tmp`` (generation ``g``, naming ``buffer-<g>``) is written and renamed over
       ``checkpoint.pt``;
    3. every other buffer folder (the previous generation, leftovers of a killed save) is removed.

    Before step 2 ``checkpoint.pt`` is the previous generation and its buffer is untouched; from step 2 on it
    is the new one, whose buffer is complete. :func:`load_run` reads the pair ``checkpoint.pt`` names.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    generation = 1 + max((_generation_of(p.name) or 0 for p in _buffer_folders(run_dir)), default=0)
    buffer_name = None
    if replay_buffer is not None:
        folder = run_dir / f"{BUFFER_PREFIX}{generation:06d}"
        tmp_folder = temporary_name(folder)
        shutil.rmtree(tmp_folder, ignore_errors=True)
        try:
            replay_buffer.dumps(tmp_folder)  # every buffer goes through its own dumps/loads pair
            stamp = {"generation": generation, "files": file_digests(tmp_folder)}  # checked before a resume loads
            (tmp_folder / GENERATION_FILE).write_text(json.dumps(stamp))
        except OSError as err:  # no partial folder beside the previous pair, which stays whole
            shutil.rmtree(tmp_folder, ignore_errors=True)
            raise OSError(err.errno, f"saving the replay buffer to {str(tmp_folder)!r} failed: {err}") from err
        tmp_folder.rename(folder)
        buffer_name = folder.name
    path = run_dir / CHECKPOINT
    tmp = temporary_name(run_dir / CHECKPOINT)
    rng = {**rng_state(), "sampling": [g.get_state() for g in sampling_generators(replay_buffer)]}
    extra = {"counters": counters.state_dict(), "rng": rng, "generation": generation, "buffer_dir": buffer_name,
             "code": code_version(),  # the commit (and whether it was dirty) of the code writing this checkpoint
             "has_buffer": buffer_name is not None,
             "prefetcher": None if prefetcher is None else prefetcher.state_dict()}
    try:
        save_agent_checkpoint(tmp, agent, cfg, extra=extra)
    except (OSError, RuntimeError) as err:  # torch.save reports a full disk as an iostream RuntimeError
        tmp.unlink(missing_ok=True)
        free = shutil.disk_usage(run_dir).free / 2**20
        raise OSError(f"writing the checkpoint {str(tmp)!r} failed ({free:.0f} MB free there): {err}") from err
    tmp.replace(path)
    _remove_buffers_except(run_dir, keep=buffer_name)
    return path


def record_evaluation(run_dir: str | Path, frames: int) -> None:
    """Note that the evaluation at ``frames`` finished (``run_dir/evaluated.json``, written atomically).

    The recipe saves a frame's checkpoint before its evaluation (a failing evaluation then loses nothing); this
    note tells :func:`load_run` that the evaluation after the last checkpoint need not run again.
    """
    tmp = temporary_name(Path(run_dir) / EVALUATED)
    tmp.write_text(json.dumps({"frames": int(frames)}))
    tmp.replace(Path(run_dir) / EVALUATED)


def load_run(run_dir: Path, agent: PixelSAC, replay_buffer=None, *, cfg: dict | None = None,
             prefetcher=None) -> RunCounters:
    """Restore what :func:`save_run` wrote into ``agent`` (and ``replay_buffer``, ``prefetcher``); returns the
    run's counters.

    Args:
        run_dir: the run's folder.
        agent: an agent built with the run's config.
        replay_buffer: the buffer to fill from the checkpoint's buffer folder (``None``: not restored).
        cfg: the config the run resumes with; compared with the stored one first
            (:func:`~torchrl_pqda.runner.config_checks.check_resume`): a change of what defines the run (algo, task,
            seed, network shape, ...) raises before anything is loaded, the safe changes are logged.
        prefetcher: the batch stream to continue where the saved one stopped.

    Raises:
        FileNotFoundError: no checkpoint, or the buffer folder it names is missing or of another generation.
        ConfigError: ``cfg`` changes a field that defines the run.
    """
    from torchrl_pqda.runner.config_checks import check_resume

    run_dir = Path(run_dir)
    path = run_dir / CHECKPOINT
    if not path.is_file():
        raise FileNotFoundError(f"resume=true but there is no checkpoint at {str(path)!r}.")
    ckpt = read_checkpoint(path, map_location=next(agent.parameters()).device)
    if cfg is not None:
        check_resume(ckpt["cfg"], cfg, source=path)
    buffer_name = ckpt.get("buffer_dir", BUFFER if ckpt.get("has_buffer") else None)
    if replay_buffer is not None and buffer_name is not None:
        folder = run_dir / buffer_name
        stamp = folder / GENERATION_FILE
        record = json.loads(stamp.read_text()) if stamp.is_file() else {}
        stored = record.get("generation")
        if not folder.is_dir() or ("generation" in ckpt and stored != ckpt["generation"]):
            raise FileNotFoundError(
                f"{str(path)!r} is generation {ckpt.get('generation')} and names the buffer folder "
                f"{str(folder)!r}, which is {'missing' if not folder.is_dir() else f'of generation {stored}'}; "
                "the run cannot resume exactly (restore the folder, or start a new run)."
            )
        verify_files(folder, record.get("files", {}))  # buffers saved before digests existed record none
    _remove_buffers_except(run_dir, keep=buffer_name)  # leftovers of a save killed before its checkpoint
    if replay_buffer is not None and buffer_name is not None:
        replay_buffer.loads(run_dir / buffer_name)  # any capacity: a resumed run may have a larger budget
    load_agent_state(agent, ckpt["agent"])
    set_rng_state(ckpt["rng"])
    for generator, state in zip(sampling_generators(replay_buffer), ckpt["rng"].get("sampling", [])):
        generator.set_state(state)
    if prefetcher is not None and ckpt.get("prefetcher") is not None:
        state = ckpt["prefetcher"]  # its queued batches index the saved rows: none without them
        prefetcher.load_state_dict(state if replay_buffer is not None and buffer_name else {**state, "queued": []})
    counters = RunCounters.from_state(ckpt["counters"])
    note = run_dir / EVALUATED
    if "evaluated" in ckpt["counters"] and note.is_file():  # the evaluation after the checkpoint finished
        done = json.loads(note.read_text())["frames"]
        if counters.evaluated < done <= counters.frames:
            counters.evaluated = done
    return counters
