"""Exported policies: encoder and actor only, the checkpoint's actions, the size limit, the manifest, and
``recipes/eval_cvdmc.py`` evaluating a policy file as it evaluates the checkpoint it came from."""

from __future__ import annotations

import copy
import json
import runpy
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_pqda.agents import PixelSAC, SACConfig
from torchrl_pqda.policy_export import export_policy, update_manifest
from torchrl_pqda.runner.checkpoint import load_agent, load_policy, save_agent_checkpoint, spec_from_bounds
from torchrl_pqda.runner.config import compose

ROOT = Path(__file__).resolve().parents[1]
ENV_CFG = {"task": "cartpole-swingup", "frame_stack": 2, "action_repeat": 8, "image_size": 32,
           "render_quality": "fast"}


def _checkpoint(path: Path, projection: str = "own", seed: int = 0, **extra) -> PixelSAC:
    torch.manual_seed(seed)
    config = SACConfig(encoder_layers=1, num_filters=4, feature_dim=8, hidden_dim=16, actor_projection=projection)
    agent = PixelSAC(spec_from_bounds([-1.0], [1.0]), in_channels=6, image_size=32, config=config)
    with torch.no_grad():  # weights away from their init, so that a weight left at init would show
        for p in agent.parameters():
            p.add_(0.1 * torch.randn_like(p))
    save_agent_checkpoint(path, agent, {"env": dict(ENV_CFG), "seed": seed, "algo": {"name": "pqda"},
                                        "eval": {"episodes": 5}, "collect": {"frames": 4000}}, extra=extra)
    return agent


def _actions(policy, seed: int = 1) -> torch.Tensor:
    pixels = torch.randint(0, 256, (16, 6, 32, 32), generator=torch.Generator().manual_seed(seed), dtype=torch.uint8)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        return policy(TensorDict(pixels=pixels, batch_size=[16]))["action"]


@pytest.mark.parametrize("projection", ["own", "shared"])
def test_exported_policy_gives_the_checkpoints_actions(tmp_path, projection):
    agent = _checkpoint(tmp_path / "checkpoint.pt", projection)
    expected = _actions(load_policy(tmp_path / "checkpoint.pt")[0])
    export_policy(tmp_path, tmp_path / "fp32.pt", dtype="fp32")
    policy, cfg = load_policy(tmp_path / "fp32.pt")
    assert torch.equal(_actions(policy), expected) and cfg["seed"] == 0
    # bf16: exactly the checkpoint's policy with its weights rounded to bf16, and close to the fp32 one
    manifest = export_policy(tmp_path / "checkpoint.pt", tmp_path / "bf16.pt")
    rounded = agent.policy.eval()
    with torch.no_grad():
        for p in rounded.parameters():
            p.copy_(p.to(torch.bfloat16))
    bf16 = _actions(load_policy(tmp_path / "bf16.pt")[0])
    assert torch.equal(bf16, _actions(rounded))
    assert (bf16 - expected).abs().max() < 0.05 and not torch.equal(bf16, expected)
    assert manifest["bytes"] == (tmp_path / "bf16.pt").stat().st_size < (tmp_path / "fp32.pt").stat().st_size


def test_export_holds_encoder_and_actor_only(tmp_path):
    agent = _checkpoint(tmp_path / "checkpoint.pt", "own")
    export_policy(tmp_path, tmp_path / "policy.pt")
    stored = torch.load(tmp_path / "policy.pt", weights_only=False)
    assert "agent" not in stored and not any("optim" in k for k in stored)
    assert set(stored["policy"]) | set(stored["dropped"]) == set(agent.policy.state_dict())
    assert stored["dropped"] and all(".head." in k for k in stored["dropped"])  # the own actor never reads it
    assert all(v.dtype == torch.bfloat16 for v in stored["policy"].values())
    n_policy = sum(v.numel() for v in stored["policy"].values())
    assert n_policy < sum(p.numel() for p in agent.parameters()) / 2  # no critic, no target networks
    with pytest.raises(ValueError, match="is an exported policy .*rebuilds the policy"):
        load_agent(tmp_path / "policy.pt")
    with pytest.raises(ValueError, match="is an exported policy"):
        export_policy(tmp_path / "policy.pt", tmp_path / "again.pt")


def test_export_over_the_size_limit_is_refused_and_writes_nothing(tmp_path):
    _checkpoint(tmp_path / "checkpoint.pt")
    with pytest.raises(ValueError, match=r"would be 0\.\d\d MB in fp32 .* over the limit of 0\.01 MB: store it in bf16"):
        export_policy(tmp_path, tmp_path / "out" / "policy.pt", dtype="fp32", max_bytes=10_000)
    assert not (tmp_path / "out" / "policy.pt").exists() and not list(tmp_path.glob("out/*.tmp"))
    with pytest.raises(ValueError, match="dtype must be one of"):
        export_policy(tmp_path, tmp_path / "p.pt", dtype="fp8")


def test_fp16_export_is_the_checkpoint_rounded_to_fp16_and_refuses_weights_beyond_its_range(tmp_path):
    agent = _checkpoint(tmp_path / "checkpoint.pt")
    expected = _actions(load_policy(tmp_path / "checkpoint.pt")[0])
    export_policy(tmp_path, tmp_path / "fp16.pt", dtype="fp16")
    rounded = copy.deepcopy(agent.policy).eval()
    with torch.no_grad():
        for p in rounded.parameters():
            p.copy_(p.to(torch.float16))
    fp16 = _actions(load_policy(tmp_path / "fp16.pt")[0])
    assert torch.equal(fp16, _actions(rounded)) and (fp16 - expected).abs().max() < 0.01
    with torch.no_grad():
        next(agent.policy.parameters()).view(-1)[0] = 1e5  # fp16's largest is 65504
    (tmp_path / "big").mkdir()
    save_agent_checkpoint(tmp_path / "big" / "checkpoint.pt", agent, {"env": dict(ENV_CFG), "seed": 0})
    with pytest.raises(ValueError, match=r"beyond fp16's range \(.+\): store them in bf16 or fp32"):
        export_policy(tmp_path / "big", tmp_path / "big.pt", dtype="fp16")
    assert not (tmp_path / "big.pt").exists()


def test_manifest_reads_the_runs_logs_and_commit(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    _checkpoint(run / "checkpoint.pt", counters={"frames": 4000, "updates": 371},
                code={"commit": "a" * 40, "dirty": False})
    (run / "scalars" / "eval").mkdir(parents=True)
    (run / "scalars" / "train").mkdir(parents=True)
    (run / "scalars" / "eval" / "return_train.csv").write_text("2000,100.5\n4000,210.25\n")
    (run / "scalars" / "train" / "episode_return.csv").write_text(
        "".join(f"{1000 * i},{float(i)}\n" for i in range(1, 13)))
    m = export_policy(run, tmp_path / "pqda-s0.pt")
    assert (m["preset"], m["task"], m["seed"], m["frames"], m["updates"]) == ("pqda", "cartpole-swingup", 0, 4000, 371)
    assert m["final_train_return"]["eval_train"] | {"policy": ""} == {
        "frames": 4000, "return": 210.25, "episodes": 5, "policy": ""}
    assert m["final_train_return"]["train_episodes"]["mean"] == pytest.approx(sum(range(3, 13)) / 10)
    assert m["trained_by"] == {"commit": "a" * 40, "dirty": False, "source": "recorded by the run's checkpoint"}
    assert m["config"]["env"] == ENV_CFG
    assert export_policy(run, tmp_path / "x.pt", commit="b" * 40)["trained_by"]["commit"] == "b" * 40
    path = update_manifest(tmp_path / "manifest.json", m)
    update_manifest(path, {**m, "file": "other.pt"})
    assert list(json.loads(path.read_text())) == ["other.pt", "pqda-s0.pt"]


def test_cli_exports_and_eval_cvdmc_takes_policy_files(tmp_path):
    for seed in (0, 1):
        (tmp_path / f"run{seed}").mkdir()
        _checkpoint(tmp_path / f"run{seed}" / "checkpoint.pt", "own", seed=seed)
    export = runpy.run_path(str(ROOT / "recipes" / "export_policy.py"))["main"]
    manifests = export([str(tmp_path / "run0"), str(tmp_path / "run1"), "--out", str(tmp_path / "policies"),
                        "--dtype", "fp32"])
    folder = tmp_path / "policies" / "cartpole-swingup"
    assert sorted(p.name for p in folder.iterdir()) == ["manifest.json", "pqda-s0.pt", "pqda-s1.pt"]
    assert set(json.loads((folder / "manifest.json").read_text())) == {"pqda-s0.pt", "pqda-s1.pt"}
    assert manifests[0]["command"].startswith("python recipes/export_policy.py ")
    evaluate = runpy.run_path(str(ROOT / "recipes" / "eval_cvdmc.py"))["main"]
    args = ["--looks", "train,color_hard", "--episodes", "1", "--max-steps", "4"]
    from_policies = evaluate(["--ckpt", str(folder / "*.pt"), *args, "--out", str(tmp_path / "a")])
    from_ckpts = evaluate(["--ckpt", str(tmp_path / "run*" / "checkpoint.pt"), *args, "--out", str(tmp_path / "b")])
    key = ("train_seed", "mode", "episode", "return", "preset")
    assert [[r[k] for k in key] for r in from_policies] == [[r[k] for k in key] for r in from_ckpts]
    assert len(from_policies) == 4


def test_cli_skips_unfinished_runs_and_current_files(tmp_path, capsys):
    export = runpy.run_path(str(ROOT / "recipes" / "export_policy.py"))["main"]
    for seed, frames in ((0, 4000), (1, 2000)):
        (tmp_path / f"run{seed}").mkdir()
        _checkpoint(tmp_path / f"run{seed}" / "checkpoint.pt", seed=seed, counters={"frames": frames})
    args = [str(tmp_path / "run0"), str(tmp_path / "run1"), "--out", str(tmp_path / "p"), "--finished-only"]
    assert [m["seed"] for m in export(args)] == [0]
    assert "2000 of 4000 frames, not finished: skipped" in capsys.readouterr().out
    assert export([*args, "--skip-current"]) == [] and "is newer, skipped" in capsys.readouterr().out


def test_cli_never_replaces_a_policy_file_without_force(tmp_path, capsys):
    """The README's export line once replaced the published 100k-frame policy with a smoke run's."""
    export = runpy.run_path(str(ROOT / "recipes" / "export_policy.py"))["main"]
    (tmp_path / "run0").mkdir()
    _checkpoint(tmp_path / "run0" / "checkpoint.pt", seed=0)
    out, where = tmp_path / "published.pt", ["--out", str(tmp_path), "--name", "published.pt"]
    export([str(tmp_path / "run0"), *where])
    before = out.read_bytes()
    with pytest.raises(SystemExit):
        export([str(tmp_path / "run0"), *where])
    assert "exists" in capsys.readouterr().err and out.read_bytes() == before
    assert export([str(tmp_path / "run0"), *where, "--force"])[0]["seed"] == 0


def test_cli_labels_a_run_with_the_preset_that_trains_it_and_refuses_another(tmp_path, capsys):
    """The diagnostic study's per_frame runs (pqda with augment.motion=per_frame) are published as pqda_paper."""
    export = runpy.run_path(str(ROOT / "recipes" / "export_policy.py"))["main"]
    agent = PixelSAC(spec_from_bounds([-1.0], [1.0]), in_channels=9, image_size=84,  # the composed env's frames
                     config=SACConfig(encoder_layers=1, num_filters=4, feature_dim=8, hidden_dim=16))
    cfg = OmegaConf.to_container(compose("algo=pqda", "augment.motion=per_frame", "seed=1"), resolve=True)
    (tmp_path / "run").mkdir()
    save_agent_checkpoint(tmp_path / "run" / "checkpoint.pt", agent, cfg)
    [manifest] = export([str(tmp_path / "run"), "--out", str(tmp_path / "p"), "--preset", "pqda_paper"])
    out = tmp_path / "p" / "cartpole-swingup" / "pqda_paper-s1.pt"
    assert (manifest["file"], manifest["preset"], manifest["trained_as"]) == (out.name, "pqda_paper", "pqda")
    assert load_policy(out)[1]["preset"] == "pqda_paper"
    with pytest.raises(SystemExit, match="2"):  # the usage error, not a traceback
        export([str(tmp_path / "run"), "--out", str(tmp_path / "p"), "--preset", "drq"])
    assert "is not a drq run: it was trained with" in capsys.readouterr().err
    assert not (tmp_path / "p" / "cartpole-swingup" / "drq-s1.pt").exists()
