"""Evaluation over benchmark modes: records, DMC-GB's summary (per-seed mean first), files, and the CLI."""

from __future__ import annotations

import csv

import pytest
import torch
from tensordict.nn import TensorDictModule

from torchrl_pqda.envs.looks import modes_from_arg
from torchrl_pqda.evaluation import (
    RECORD_FIELDS,
    bar_chart,
    evaluate,
    markdown_table,
    mode_env_factory,
    summarise,
    write_csv,
)

ENV_CFG = {"task": "cartpole-swingup", "frame_stack": 2, "action_repeat": 8, "image_size": 32,
           "render_quality": "fast"}


def _constant_policy(value: float = 0.5) -> TensorDictModule:
    return TensorDictModule(lambda p: torch.full((*p.shape[:-3], 1), value), ["pixels"], ["action"])


def test_evaluate_records_per_episode_and_mode():
    make = mode_env_factory(ENV_CFG)
    recs = evaluate(_constant_policy(), make, ["train", "cvdmc_color_hard_video_hard"], episodes=2, seed=45,
                    checkpoint="c", task="cartpole-swingup", max_steps=4)
    assert [(r["mode"], r["episode"]) for r in recs] == [
        ("train", 0), ("train", 1), ("cvdmc_color_hard_video_hard", 0), ("cvdmc_color_hard_video_hard", 1)]
    assert all(set(RECORD_FIELDS) <= set(r) and r["length"] == 4 and r["train_seed"] == 3 for r in recs)
    # same initial states in every mode: a constant policy gets the same return whatever the look
    assert recs[0]["return"] == pytest.approx(recs[2]["return"])
    with pytest.raises(ValueError, match="valid modes"):
        evaluate(_constant_policy(), make, ["video_medium"], episodes=1, seed=0)


def test_summarise_means_over_episodes_per_seed_first(tmp_path):
    recs = [{"checkpoint": "", "task": "t", "env_seed": s + 42, "mode": "video_hard", "episode": e,
             "train_seed": s, "return": r, "length": 1}
            for s, e, r in [(0, 0, 100.0), (0, 1, 300.0), (0, 2, 200.0), (1, 0, 400.0)]]
    (row,) = summarise(recs)
    assert (row["mean"], row["std"], row["seeds"], row["episodes"]) == (300.0, 100.0, 2, 4)
    path = write_csv(recs, tmp_path / "e.csv")
    assert len(list(csv.DictReader(path.open()))) == 4
    assert "300 ± 100" in markdown_table([row])
    assert bar_chart([row], tmp_path / "b.png").stat().st_size > 0


def test_cli_with_checkpoints(tmp_path):
    import runpy
    from pathlib import Path

    from torchrl_pqda.agents import PixelSAC, SACConfig
    from torchrl_pqda.runner.checkpoint import save_agent_checkpoint, spec_from_bounds

    main = runpy.run_path(str(Path(__file__).parents[2] / "recipes" / "eval_cvdmc.py"))["main"]
    config = SACConfig(encoder_layers=1, num_filters=4, feature_dim=8, hidden_dim=16)
    ckpts = []
    for seed in (0, 1):
        torch.manual_seed(seed)
        agent = PixelSAC(spec_from_bounds([-1.0], [1.0]), in_channels=6, image_size=32, config=config)
        path = tmp_path / f"seed{seed}.pt"
        save_agent_checkpoint(path, agent, {"env": dict(ENV_CFG), "seed": seed})
        ckpts.append(str(path))
    out = tmp_path / "eval"
    clips = tmp_path / "clips"
    _write_clips(clips)
    recs = main(["--ckpt", str(tmp_path / "seed*.pt"), "--looks", "train,video_hard", "--episodes", "1",
                 "--max-steps", "3", "--video-hard-dir", str(clips), "--out", str(out)])
    assert {(r["train_seed"], r["env_seed"], r["mode"]) for r in recs} == {
        (0, 42, "train"), (0, 42, "video_hard"), (1, 43, "train"), (1, 43, "video_hard")}
    assert (out / "episodes.csv").is_file() and (out / "summary.png").is_file()
    summary = (out / "summary.md").read_text()
    assert f"| video_hard | {clips}: 2 videos | – | 1 |" in summary and "Training backgrounds" in summary
    assert f"Warning: video_hard: 1 episodes show 1 of its 2 clips ({clips}); walk at least 2" in summary
    # a checkpoint that trained on those clips is refused before any episode runs
    save_agent_checkpoint(tmp_path / "aug.pt", agent, {"env": dict(ENV_CFG), "seed": 0,
                                                      "augment": {"kind": "fbda", "background": str(clips),
                                                                  "kinds": {"fbda": {"background": str(clips)}}}})
    with pytest.raises(ValueError, match="video_hard would be evaluated on training backgrounds"):
        main(["--ckpt", str(tmp_path / "aug.pt"), "--looks", "train,video_hard", "--episodes", "1",
              "--video-hard-dir", str(clips), "--out", str(tmp_path / "refused")])
    assert not (tmp_path / "refused").exists()


def _write_clips(folder, n: int = 2) -> None:
    import cv2
    import numpy as np

    folder.mkdir()
    for i in range(n):
        w = cv2.VideoWriter(str(folder / f"video{i}.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 25, (32, 32))
        for _ in range(3):
            w.write(np.full((32, 32, 3), 60 * (i + 1), np.uint8))
        w.release()


def test_evaluate_runs_the_policys_deterministic_action():
    """A stochastic actor (its samples differ from its mean): every action evaluation took is the mean on the
    frames it saw. Fails when the rollout samples (made as a bug in a copy: ``set_exploration_type`` dropped
    from ``evaluate``; this test failed)."""
    from tensordict import TensorDict
    from tensordict.nn import TensorDictSequential
    from torchrl.data import Bounded
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from torchrl_pqda.modules.heads import make_actor

    torch.manual_seed(0)
    features = TensorDictModule(lambda p: p.float().flatten(-3)[..., :8] / 255, ["pixels"], ["feature"])
    actor = TensorDictSequential(features, make_actor(Bounded(-1, 1, shape=(1,)), 8, 16))
    seen = []

    def record(module, args, out):
        seen.append(out.select("pixels", "action").clone())

    actor.register_forward_hook(record)
    evaluate(actor, mode_env_factory(ENV_CFG), ["train"], episodes=1, seed=42, max_steps=6)
    rows = torch.stack(seen)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        mean = actor(TensorDict(pixels=rows["pixels"], batch_size=rows.shape))["action"]
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        sampled = actor(TensorDict(pixels=rows["pixels"], batch_size=rows.shape))["action"]
    assert not torch.allclose(sampled, mean)  # a policy where the two differ
    torch.testing.assert_close(rows["action"], mean)


def test_robot_looks_evaluate_like_benchmark_modes():
    assert modes_from_arg("robot") == ["train", "test1", "test2", "test3", "test4", "test5"]
    make = mode_env_factory({"task": "robot-reach", "frame_stack": 3, "image_size": 84, "render_quality": "fast"})
    policy = lambda td: td.set("action", torch.zeros(*td.batch_size, 3))
    records = evaluate(policy, make, ["train", "test3"], episodes=1, seed=42, max_steps=3)
    assert [r["mode"] for r in records] == ["train", "test3"]
    # same initial states and a still arm: only the look differs, so the returns match
    assert records[0]["return"] == records[1]["return"]
