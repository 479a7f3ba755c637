"""Exported policies: a run's encoder and actor alone, in a file small enough to publish, with a manifest.

:func:`export_policy` reads a run checkpoint (or any agent checkpoint) and writes what
:func:`~torchrl_pqda.runner.checkpoint.load_policy` needs to rebuild the policy that drove the agent (``"pixels"`` ->
``"action"``): the training config, the action bounds, the input shape and the policy's weights. Nothing a
resume needs goes in: no critic, no target networks, no temperature, no optimiser, no replay buffer. Only the
weights the policy's forward reads are kept (an actor with its own projection never reads the encoder's
projection head, which is left out and named in ``"dropped"``). Weights are stored in bf16 by default (half
of fp32's bytes; loading casts them back to the policy's dtypes), or fp16 (as many bytes, 3 more mantissa bits,
a narrower range: refused when a weight falls outside it), and a file over ``max_bytes`` (8 MB) is refused.
Before a file is written its policy is rebuilt from it and must give the checkpoint's actions on fixed frames
(exactly, with the checkpoint's weights rounded to the stored dtype).

The manifest (:func:`policy_manifest`) says where the policy comes from: preset, task, seed, frames and updates,
the final training returns (the run's last deterministic evaluation on the train look, and its last training
episodes), the commit that trained it, the full config. It is stored in the file and gathered, one entry per
file, in a ``manifest.json`` beside it (:func:`update_manifest`).
"""

from __future__ import annotations

import copy
import hashlib
import io
import json
import os
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_pqda.runner.checkpoint import CHECKPOINT, POLICY_FORMAT, load_agent, load_policy, read_checkpoint
from torchrl_pqda.runner.code_version import code_version
from torchrl_pqda.runner.config import preset_of
from torchrl_pqda.runner.config_checks import as_preset
from torchrl_pqda.runner.run_dir import temporary_name

__all__ = ["MAX_BYTES", "export_policy", "policy_manifest", "read_weights", "update_manifest"]

MAX_BYTES = 8 * 2**20  # 8 MB: the largest exported policy file (published policies stay small)
DTYPES = {"bf16": torch.bfloat16, "fp16": torch.float16, "fp32": torch.float32}
VERSION = 1
PROBE_FRAMES = 4  # fixed frames an export is checked on


def read_weights(policy: torch.nn.Module, in_channels: int, image_size: int) -> tuple[dict, list[str]]:
    """The policy's state entries its forward reads, and the names of those it never reads.

    One forward on a frame of the given shape runs hooks on every module; the parameters and buffers of the
    modules that ran are kept (an actor with its own projection skips the encoder's head).
    """
    ran: set[int] = set()
    hooks = [m.register_forward_hook(lambda mod, *_: ran.add(id(mod))) for m in policy.modules()]
    try:
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            policy(TensorDict(pixels=torch.zeros(1, in_channels, image_size, image_size, dtype=torch.uint8),
                              batch_size=[1]))
    finally:
        for h in hooks:
            h.remove()
    owner = {f"{name}.{p}" if name else p: id(m) for name, m in policy.named_modules()
             for p, _ in [*m.named_parameters(recurse=False), *m.named_buffers(recurse=False)]}
    state = policy.state_dict()
    dropped = sorted(k for k in state if k in owner and owner[k] not in ran)
    return {k: v for k, v in state.items() if k not in dropped}, dropped


def _probe_actions(policy: torch.nn.Module, in_channels: int, image_size: int) -> torch.Tensor:
    gen = torch.Generator().manual_seed(0)
    pixels = torch.randint(0, 256, (PROBE_FRAMES, in_channels, image_size, image_size), generator=gen,
                           dtype=torch.uint8)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        return policy(TensorDict(pixels=pixels, batch_size=[PROBE_FRAMES]))["action"]


def _csv_points(path: Path) -> list[tuple[int, float]]:
    if not path.is_file():
        return []
    points = []
    for line in path.read_text().split():
        frames, value = line.split(",")
        points.append((int(float(frames)), float(value)))
    return points


def policy_manifest(ckpt: dict, source: Path, *, commit: str | None = None, last_episodes: int = 10) -> dict:
    """Where a policy comes from, read from its checkpoint and the run's logs beside it.

    Args:
        ckpt: the checkpoint (:func:`~torchrl_pqda.runner.checkpoint.read_checkpoint`).
        source: its path; its folder is the run dir whose csv logs give the final returns.
        commit: the commit that trained the run, when the caller knows it better than the checkpoint.
        last_episodes: training episodes averaged for ``final_train_return["train_episodes"]``.

    The commit is, in order: ``commit``; the one the checkpoint recorded (runs since the field existed); else the
    HEAD of the git checkout holding the run dir *at export time* (right when the run trained from that checkout
    and it has not moved since: ``trained_by["source"]`` says which).
    """
    cfg, counters, run_dir = ckpt["cfg"], ckpt.get("counters", {}), source.parent
    if commit:
        trained_by = {"commit": commit, "dirty": None, "source": "given at export"}
    elif ckpt.get("code"):
        trained_by = {**ckpt["code"], "source": "recorded by the run's checkpoint"}
    else:
        found = code_version(run_dir)
        trained_by = {**(found or {"commit": None, "dirty": None}),
                      "source": "HEAD of the git checkout holding the run dir, at export (the checkpoint records none)"}
    evals = _csv_points(run_dir / "scalars" / "eval" / "return_train.csv")
    episodes = _csv_points(run_dir / "scalars" / "train" / "episode_return.csv")[-last_episodes:]
    returns = {
        "eval_train": None if not evals else {"frames": evals[-1][0], "return": evals[-1][1],
                                              "episodes": cfg.get("eval", {}).get("episodes"),
                                              "policy": "deterministic, the eval env (seed + eval.seed_offset)"},
        "train_episodes": None if not episodes else {
            "episodes": len(episodes), "mean": sum(r for _, r in episodes) / len(episodes),
            "last_frames": episodes[-1][0], "policy": "stochastic, the training env"},
    }
    return {"preset": preset_of(cfg), "task": cfg["env"]["task"], "seed": cfg["seed"],
            "frames": counters.get("frames"), "updates": counters.get("updates"),
            "final_train_return": returns, "trained_by": trained_by, "source": str(source),
            "exported_by": code_version(), "config": cfg}


def export_policy(source: str | os.PathLike, out: str | os.PathLike, *, dtype: str = "bf16",
                  max_bytes: int = MAX_BYTES, commit: str | None = None, preset: str | None = None) -> dict:
    """Write the policy of a checkpoint (or of a run dir's ``checkpoint.pt``) to ``out``; returns its manifest.

    Args:
        source: a run dir or a checkpoint file of ``recipes/pqda_sac.py``.
        out: the policy file to write (its folder is created); written atomically, only once checked.
        dtype: ``"bf16"`` (default), ``"fp16"`` or ``"fp32"``: how the weights are stored. Rounding is a change of
            policy: ``results/study/precision/`` measured what bf16's does to a return.
        max_bytes: the largest file allowed.
        commit: the commit that trained the run (see :func:`policy_manifest`).
        preset: label the policy with this preset instead of the run's, when it trains the same run
            (:func:`~torchrl_pqda.runner.config_checks.as_preset`; the manifest's ``trained_as`` keeps the run's).

    Raises:
        ValueError: the file would exceed ``max_bytes``, ``dtype`` is unknown, a weight is beyond ``dtype``'s range,
            the source is an exported policy, or the rebuilt policy does not reproduce the checkpoint's actions.
        ConfigError: ``preset`` would train another run than the checkpoint's.

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from torchrl_pqda.agents import PixelSAC, SACConfig
        >>> from torchrl_pqda.runner.checkpoint import save_agent_checkpoint, spec_from_bounds
        >>> agent = PixelSAC(spec_from_bounds([-1.0], [1.0]), in_channels=6, image_size=32,
        ...                  config=SACConfig(encoder_layers=1, num_filters=4, feature_dim=8, hidden_dim=16))
        >>> folder = Path(tempfile.mkdtemp())
        >>> cfg = {"env": {"task": "cartpole-swingup", "image_size": 32}, "seed": 0}
        >>> save_agent_checkpoint(folder / "checkpoint.pt", agent, cfg)
        >>> manifest = export_policy(folder, folder / "policy.pt")
        >>> manifest["dtype"], manifest["bytes"] < 100_000, manifest["seed"]
        ('bf16', True, 0)
    """
    if dtype not in DTYPES:
        raise ValueError(f"dtype must be one of {sorted(DTYPES)}, got {dtype!r}.")
    source, out = Path(source), Path(out)
    if source.is_dir():
        source = source / CHECKPOINT
    ckpt = read_checkpoint(source)
    trained_as = preset_of(ckpt["cfg"])
    relabelled = preset not in (None, trained_as)
    if relabelled:
        ckpt = {**ckpt, "cfg": as_preset(ckpt["cfg"], preset, source=source)}
    agent, _, _ = load_agent(source)  # refuses an exported policy: it names the file
    shape = (ckpt["in_channels"], ckpt["image_size"])
    weights, dropped = read_weights(agent.policy, *shape)
    stored = {k: v.detach().to(DTYPES[dtype]) if v.is_floating_point() else v.detach() for k, v in weights.items()}
    beyond = [k for k, v in stored.items() if v.is_floating_point() and not v.isfinite().all()]
    if beyond:
        raise ValueError(f"weights of {str(source)!r} are beyond {dtype}'s range ({', '.join(beyond)}): store them "
                         "in bf16 or fp32.")
    manifest = policy_manifest(ckpt, source, commit=commit) | ({"trained_as": trained_as} if relabelled else {})
    manifest |= {"file": out.name, "dtype": dtype, "weights": sum(v.numel() for v in stored.values()),
                 "dropped": dropped}
    payload = {k: ckpt[k] for k in ("cfg", "sac_config", "action_low", "action_high", "in_channels", "image_size")}
    payload |= {"format": POLICY_FORMAT, "version": VERSION, "policy": stored, "dropped": dropped,
                "manifest": manifest}
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    data = buffer.getvalue()
    if len(data) > max_bytes:
        raise ValueError(f"the policy of {str(source)!r} would be {len(data) / 2**20:.2f} MB in {dtype} "
                         f"({manifest['weights']} weights), over the limit of {max_bytes / 2**20:.2f} MB: "
                         f"{'store it in bf16 (dtype=bf16), or ' if dtype != 'bf16' else ''}raise max_bytes.")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_name(out)
    tmp.write_bytes(data)
    try:
        rebuilt, _ = load_policy(tmp)
        reference = copy.deepcopy(agent.policy).eval()
        with torch.no_grad():  # the checkpoint's weights as the file stores them
            for name, value in reference.state_dict().items():
                if name in stored:
                    value.copy_(stored[name])
        expected, got = _probe_actions(reference, *shape), _probe_actions(rebuilt, *shape)
        if not torch.equal(expected, got):
            raise ValueError(f"the policy rebuilt from the export of {str(source)!r} gives other actions than the "
                             f"checkpoint's (max difference {(expected - got).abs().max():.3g}): not written.")
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    tmp.replace(out)
    return manifest | {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def update_manifest(path: str | os.PathLike, entry: dict) -> Path:
    """Add (or replace) ``entry`` in the ``manifest.json`` at ``path``, keyed by ``entry["file"]``; atomic."""
    path = Path(path)
    entries = json.loads(path.read_text()) if path.is_file() else {}
    entries[entry["file"]] = entry
    tmp = temporary_name(path)
    tmp.write_text(json.dumps(dict(sorted(entries.items())), indent=1, default=str) + "\n")
    tmp.replace(path)
    return path
