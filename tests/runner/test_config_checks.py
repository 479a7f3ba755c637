"""Config checks: every field before anything is built, data and disk at preflight, a resume against the stored
config (what defines the run is refused, naming the field; the budget, logging and eval may change)."""

import logging
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict

from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.config_checks import ConfigError, as_preset, check_resume, preflight, validate_config

ROOT = Path(__file__).resolve().parents[2]


def config(*overrides):
    return compose("budget=smoke", *overrides)


@pytest.mark.parametrize("override,field", [
    ("algo=sac", "preset"), ("seed=1", "seed"), ("task=cartpole-balance", "env.task"),
    ("task=walker-walk", "env.task"), ("agent.hidden_dim=256", "agent.hidden_dim"),
])
def test_resume_refuses_a_change_that_defines_the_run_naming_the_field(override, field):
    with pytest.raises(ConfigError, match=rf"refuses a different run: .*{field}="):
        check_resume(config(), config(override), source="run/checkpoint.pt")


def test_resume_allows_the_budget_length_logging_and_eval_and_logs_them(caplog):
    with caplog.at_level(logging.WARNING, logger="torchrl_pqda.runner.config_checks"):
        changed = check_resume(config(), config("collect.frames=160", "eval.episodes=3", "logger.log_every=7",
                                                "buffer.prefetch=0", "checkpoint.every_frames=96", "precision=fp32",
                                                "agent.channels_last=false", "threads=2"))
    assert {line.split(":")[0] for line in changed} == {
        "collect.frames", "eval.episodes", "logger.log_every", "buffer.prefetch",
        "checkpoint.every_frames", "precision", "agent.channels_last", "threads"}
    assert "collect.frames: 96 -> 160" in caplog.text


def test_a_run_takes_another_presets_label_only_when_that_preset_trains_it():
    """pqda with augment.motion=per_frame is pqda_paper's run (the diagnostic study's per_frame runs are published
    as pqda_paper); plain pqda and drq are not; the length and the evaluation may differ."""
    def run(*overrides):
        return OmegaConf.to_container(compose(*overrides, "seed=2", "collect.frames=96", "eval.looks=[video_hard]"),
                                      resolve=True)

    labelled = as_preset(run("algo=pqda", "augment.motion=per_frame"), "pqda_paper")
    assert labelled["preset"] == "pqda_paper" and labelled["augment"]["motion"] == "per_frame"
    with pytest.raises(ConfigError, match=r"^run/checkpoint.pt is not a pqda_paper run: it was trained with "
                                          r"augment.kinds.fbda.motion=None where pqda_paper has 'per_frame'"):
        as_preset(run("algo=pqda"), "pqda_paper", source="run/checkpoint.pt")
    with pytest.raises(ConfigError, match=r"agent.consistency='none' where pqda has 'paqc'"):
        as_preset(run("algo=drq"), "pqda")
    with pytest.raises(ConfigError, match=r"agent.hidden_dim=256 where pqda_paper has 1024 \(budget=cpu, "):
        as_preset(run("algo=pqda_paper", "agent.hidden_dim=256"), "pqda_paper")
    paper_scale = as_preset(run("algo=pqda", "augment.motion=per_frame", "budget=paper"), "pqda_paper")
    assert paper_scale["agent"]["encoder_layers"] == 11  # a stored config does not name its budget: each is tried
    with pytest.raises(ConfigError, match=r"\(budget=paper, the closest\)"):
        as_preset(run("algo=pqda", "budget=paper"), "pqda_paper")


@pytest.mark.parametrize("override,message", [
    ("eval.looks=[nope]", r"eval.looks\[0\]='nope' is not a look of cartpole-swingup; valid looks"),
    ("eval.looks=[test1]", r"eval.looks\[0\]='test1'"),  # a robot look on a dm_control task
    ("augment.background=/no/such/folder", "augment.background='/no/such/folder': expected 'skimage'"),
    ("collect.frames=0", r"collect.frames=0: expected an integer >= 1"),
    ("collect.frames=-100", r"collect.frames=-100"),
    ("eval.every_frames=0", r"eval.every_frames=0"),
    ("checkpoint.every_frames=0", r"checkpoint.every_frames=0"),
    ("collect.utd=-1", r"collect.utd=-1"),
    ("buffer.batch_size=20", r"buffer.batch_size=20 exceeds the buffer's capacity of 12 transitions"),
    ("agent.batch_size=20", r"buffer.batch_size \(= agent.batch_size\)=20 exceeds the buffer's capacity"),
    ("buffer.batch_size=4", r"agent.batch_size=8 exceeds buffer.batch_size=4: the SAC loss trains on the first"),
    ("collect.burst_updates=-3", r"collect.burst_updates=-3"),
    ("agent.lmbda=nan", r"agent.lmbda=nan: expected a finite number"),
    ("collect.frames=150", r"multiple of env.action_repeat=8 .*use 144 or 152"),
    ("agent.critic_lr=0", r"agent.critic_lr=0"),
    ("logger.backend=mlflow", r"logger.backend='mlflow': expected one of"),
    ("precision=fp16", r"precision='fp16': expected one of \['fp32', 'bf16', 'auto'\]"),
])
def test_bad_settings_fail_before_anything_is_built_naming_the_field(override, message):
    with pytest.raises(ConfigError, match=message):
        validate_config(config(override))


def test_every_preset_and_budget_passes():
    # presets on the default (cpu) budget: the smoke buffer holds 12 transitions, fewer than SODA's 256-row batch
    for preset in sorted(p.stem for p in (ROOT / "configs" / "algo").glob("*.yaml")):
        validate_config(compose(f"algo={preset}"))
    for budget in ("cpu", "paper"):
        validate_config(config(f"budget={budget}"))


class FakeEnv:
    batch_size = torch.Size([])

    def fake_tensordict(self):
        return TensorDict(pixels=torch.zeros(9, 84, 84, dtype=torch.uint8),
                          mask=torch.zeros(3, 84, 84, dtype=torch.uint8),
                          next=TensorDict(pixels=torch.zeros(9, 84, 84, dtype=torch.uint8),
                                          mask=torch.zeros(3, 84, 84, dtype=torch.uint8)))


def test_preflight_builds_eval_sources_and_runs_the_augmentations_before_the_first_step(tmp_path):
    from torchrl_pqda.runner.factories import make_buffer

    def broken_factory(mode, seed):
        raise FileNotFoundError(f"video folder {str(tmp_path)!r} holds no videos")

    cfg = config("eval.looks=[video_hard]", "augment.pool_size=4")
    with pytest.raises(ConfigError, match=r"eval.looks\[0\]='video_hard' cannot be built .*holds no videos"):
        preflight(cfg, FakeEnv(), make_buffer(cfg, scratch_dir=str(tmp_path / "s1")), broken_factory)
    (tmp_path / "empty").mkdir()
    cfg = config(f"augment.background={tmp_path / 'empty'}", "augment.pool_size=4")
    with pytest.raises(ConfigError, match="sampling-time augmentations fail .*augment.background"):
        preflight(cfg, FakeEnv(), make_buffer(cfg, scratch_dir=str(tmp_path / "s2")), broken_factory)
    cfg = config("augment.pool_size=4")
    preflight(cfg, FakeEnv(), make_buffer(cfg, scratch_dir=str(tmp_path / "s3")), broken_factory)  # passes


def test_preflight_refuses_a_run_the_disk_cannot_hold_with_the_numbers(tmp_path, monkeypatch):
    """Before: budget=paper with buffer.scratch_dir on a 10 MB filesystem took a 14 GB sparse memmap and died of
    SIGBUS after 2928 frames."""
    import shutil

    from torchrl_pqda.runner.factories import make_buffer

    cfg = config("budget=paper", f"run_dir={tmp_path / 'run'}", "augment.pool_size=4")
    buffer = make_buffer(cfg, scratch_dir=str(tmp_path / "scratch"))
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage._replace(free=10 * 2**20))
    with pytest.raises(OSError, match=r"needs (3[6-9]|4\d)\.\d\d GB at its peak .*0\.01 GB are free"):
        preflight(cfg, FakeEnv(), buffer, lambda mode, seed: None)  # 13 GB of rows, scratch + two generations


def test_resume_ignores_the_nodes_of_masks_augmentations_and_methods_the_run_does_not_use():
    """A release that changes SODA's learning rate must not refuse to resume a pqda run; a change of the run's own
    augmentation still does."""
    old = {"seed": 0, "method": {"kind": "none", "kinds": {"soda": {"lr": 1e-3}}},
           "augment": {"kind": ["fbda"], "kinds": {"fbda": {"motion": None}, "overlay": {"alpha": 0.5}}}}
    now = {"seed": 0, "method": {"kind": "none", "kinds": {"soda": {"lr": 3e-4}}},
           "augment": {"kind": ["fbda"], "kinds": {"fbda": {"motion": None}, "overlay": {"alpha": 0.4}}}}
    assert check_resume(old, now) == []
    now["augment"]["kinds"]["fbda"]["motion"] = "per_frame"
    with pytest.raises(ConfigError, match="augment.kinds.fbda.motion=None, now augment.kinds.fbda.motion='per_frame'"):
        check_resume(old, now)
