"""The recipe: every preset builds and updates; a tiny run writes logs and a checkpoint; resume continues."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from torchrl.collectors import Collector

from torchrl_pqda.data.replay import select_stored
from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.factories import make_agent, make_buffer, make_sampling_transforms, make_train_env

ROOT = Path(__file__).resolve().parents[2]
PRESETS = sorted(p.stem for p in (ROOT / "configs" / "algo").glob("*.yaml"))


def config(*overrides):
    return compose("budget=smoke", *overrides)


def test_all_paper_presets_exist():
    expected = {"pqda", "sac", "drq", "svea", "sac_paqc", "pqda_q_orig", "pqda_gt_mask", "pqda_bg_only",
                "pqda_overlay", "soda", "srm", "sgqn", "sgqn_paqc", "sgqn_gmm", "smg", "smg_paqc", "smg_gmm"}
    assert expected <= set(PRESETS)


@pytest.mark.parametrize("preset", PRESETS)
def test_preset_collects_stores_and_updates(preset, tmp_path):
    cfg = config(f"algo={preset}", "buffer.prefetch=0", "augment.pool_size=8")
    if cfg.method.kind != "none":  # the method's terms run on the first update, not every other one
        cfg = config(f"algo={preset}", "buffer.prefetch=0", "augment.pool_size=8", f"method.kinds.{cfg.method.kind}.every=1")
    env = make_train_env(cfg)
    agent = make_agent(cfg, env)
    buffer = make_buffer(cfg, scratch_dir=str(tmp_path))
    collector = Collector(env, agent.policy, frames_per_batch=6, total_frames=6, init_random_frames=6,
                          auto_register_policy_transforms=False)
    for data in collector:
        buffer.extend(select_stored(data))
    collector.shutdown()
    sample = buffer.sample()
    assert sample["pixels"].dtype == torch.uint8 and sample.batch_size == (cfg.buffer.batch_size,)
    assert ("mask" in sample) == (cfg.mask.kind != "none")
    written = {k for t in make_sampling_transforms(cfg) for k in t.out_keys} - {"pixels", "mask", ("next", "pixels")}
    assert ("pixels_aug" in written) == ("pixels_aug" in sample)
    assert all(sample[k].dtype == torch.uint8 for k in written)  # every augmented view is in the batch
    metrics = agent.update(sample)
    expected = {"none": set(), "paqc": {"loss_paqc"}, "q_orig": {"loss_q_orig"}, "svea": {"loss_svea"}}
    method_terms = {"soda": {"loss_soda"}, "sgqn": {"loss_attribution"},
                    "smg": {"loss_recon", "loss_back", "loss_action", "loss_fore"}}  # SMG's mask term waits 1000
    expected = expected[cfg.agent.consistency] | method_terms.get(cfg.method.kind, set())
    assert expected <= set(metrics)
    assert all(torch.isfinite(torch.tensor(v)) for v in metrics.values())


def test_inconsistent_configs_raise(tmp_path):
    with pytest.raises(ValueError, match="mask"):
        make_buffer(config("algo=sac", "augment.kind=fbda", f"run_dir={tmp_path}"))
    with pytest.raises(ValueError, match="augment.kind"):
        cfg = config("algo=sac", "agent.consistency=paqc", f"run_dir={tmp_path}")  # building these makes run_dir
        make_agent(cfg, make_train_env(cfg))


def test_an_augmentation_or_background_is_added_by_config_alone():
    from torchrl_pqda.data import BackgroundSource
    from torchrl_pqda.runner.factories import make_sampling_transforms
    from torchrl_pqda.transforms import FBDATransform, RandomConv

    node = "{_target_:torchrl_pqda.transforms.RandomConv,kernel_size:5}"
    cfg = config("algo=drq", f"+augment.kinds.conv5={node}", "augment.kind=conv5")
    *shifts, conv = make_sampling_transforms(cfg)
    assert isinstance(conv, RandomConv) and conv.kernel_size == 5 and conv.out_keys == ["pixels_aug"]
    assert len(shifts) == 2  # the preset's weak shifts run first
    background = "{_target_:torchrl_pqda.data.default_background,pool_size:8}"
    fbda = make_sampling_transforms(config("algo=pqda", f"augment.background={background}"))[-1]
    assert isinstance(fbda, FBDATransform) and isinstance(fbda.background, BackgroundSource)
    with pytest.raises(ValueError, match="augment.kind must be 'none' or one of .*'fbda'.*got 'nope'"):
        make_sampling_transforms(config("augment.kind=nope"))
    with pytest.raises(ValueError, match="mask.kind must be 'none' or one of .*'gmm'.*got 'nope'"):
        make_train_env(config("mask.kind=nope"))


def run_recipe(run_dir, *overrides):
    env = {**os.environ, "MUJOCO_GL": "egl", "RL_WARNINGS": "False"}
    cmd = [sys.executable, str(ROOT / "recipes" / "pqda_sac.py"), "budget=smoke", f"run_dir={run_dir}",
           "logger.log_every=2", "augment.pool_size=16", *overrides]
    proc = subprocess.run(cmd, check=False, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


@pytest.mark.slow
def test_smoke_run_writes_logs_and_checkpoint_then_resumes(tmp_path):
    run_dir = tmp_path / "run"
    out = run_recipe(run_dir, "eval.looks=[color_hard]", "collect.burst_updates=3")
    assert "done: 96 frames" in out
    ckpt = torch.load(run_dir / "checkpoint.pt", weights_only=False)
    # updates start once the 48 seed frames are in: a burst of 3, then agent steps 6..12 each update once
    assert ckpt["counters"]["frames"] == 96 and ckpt["counters"]["updates"] == 3 + 7
    assert (run_dir / "scalars" / "eval" / "return_train.csv").is_file()
    assert (run_dir / "scalars" / "eval" / "return_color_hard.csv").is_file()  # test modes beside the train look
    assert (run_dir / "scalars" / "train" / "loss_paqc.csv").is_file()
    assert (run_dir / "buffer-000002").is_dir()  # the buffer of the second checkpoint (48 and 96 frames)

    out = run_recipe(run_dir, "resume=true", "collect.frames=160", "collect.burst_updates=3")
    assert "done: 160 frames, 18 updates" in out  # 8 more agent steps, one update each, and no second burst
    ckpt = torch.load(run_dir / "checkpoint.pt", weights_only=False)
    assert ckpt["counters"]["frames"] == 160
    evals = (run_dir / "scalars" / "eval" / "return_train.csv").read_text().split()
    assert [line.split(",")[0] for line in evals] == ["96", "160"]
    again = run_recipe(run_dir, "resume=true", "collect.frames=160", "collect.burst_updates=3")  # finished already
    assert f"last eval return {float(evals[-1].split(',')[1]):.1f}" in again  # not nan: the logged last eval


def test_paper_budget_is_dmcgb_schedule_in_agent_steps():
    from torchrl_pqda.runner.factories import buffer_capacity

    cfg = config("budget=paper", "task=walker-walk")  # action repeat 4: 500k agent steps are 2M frames
    assert (cfg.collect.frames, cfg.collect.seed_frames, cfg.eval.every_frames) == (2_000_000, 4000, 40_000)
    assert (cfg.collect.burst_updates, cfg.eval.episodes, cfg.buffer.batch_size) == (1000, 30, 128)
    assert (cfg.agent.encoder_layers, cfg.agent.feature_dim) == (11, 100)
    assert (cfg.agent.critic_first, cfg.agent.actor_projection, cfg.agent.next_action) == (True, "own", "online")
    cpu = config("budget=cpu").agent  # the cpu budget keeps the cheaper three (DMC-GB's cost update time)
    assert (cpu.critic_first, cpu.actor_projection, cpu.next_action, cpu.init) == (False, "shared", "target", "dmcgb")
    assert buffer_capacity(cfg) == 500_000 + 2000 + 1  # every transition, and 2000 episodes' first frames
    assert config("budget=paper", "task=cartpole-swingup").collect.frames == 4_000_000


def test_buffer_rows_are_the_transitions_a_run_collects_and_their_episodes_first_frames():
    from torchrl_pqda.runner.factories import buffer_capacity

    cfg = config("budget=cpu")  # 40k frames at action repeat 8: 5000 transitions, 40 episodes of 125 steps
    assert buffer_capacity(cfg) == 5000 + 40 + 1
    assert buffer_capacity(config("budget=cpu", "buffer.capacity=100")) == 100 + 1 + 1
    assert buffer_capacity(config("budget=cpu", "task=walker-walk")) == 10_000 + 40 + 1  # episodes of 250
