"""The recipe in process, end to end: it saves before it evaluates, the same seed gives the same run (prefetch,
resume and evaluations included), and non-finite actions stop it with the last good checkpoint kept."""

import importlib.util
from pathlib import Path

import pytest
import torch

from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.config_checks import ConfigError
from torchrl_pqda.runner.divergence import DivergenceError
from torchrl_pqda.runner.run_logs import is_finished

ROOT = Path(__file__).resolve().parents[2]


def config(*overrides):
    return compose("budget=smoke", *overrides)


class Killed(BaseException):
    """A kill: not an Exception, so nothing on the way up catches it."""


def load_recipe():
    spec = importlib.util.spec_from_file_location("pqda_sac_recipe", ROOT / "recipes" / "pqda_sac.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def fake_evaluate(fail=False):
    """A stand-in for the episodes of an evaluation (rendering 1000 frames costs ~10 s here)."""

    def evaluate(policy, make_env, modes, episodes, seed):
        if fail:
            raise RuntimeError("evaluation crashed")
        return [{"task": "t", "mode": m, "train_seed": 0, "return": 1.0} for m in modes]

    return evaluate


SMALL = ["agent.hidden_dim=32", "agent.num_filters=8", "augment.pool_size=8", "logger.log_every=2"]


@pytest.mark.slow
def test_recipe_saves_before_evaluating_and_resume_finishes_the_evaluation(tmp_path, monkeypatch):
    recipe = load_recipe()
    run_dir = tmp_path / "run"
    monkeypatch.setattr(recipe, "evaluate", fake_evaluate(fail=True))
    with pytest.raises(RuntimeError, match="evaluation crashed"):
        recipe.main(config(f"run_dir={run_dir}", *SMALL))
    stored = torch.load(run_dir / "checkpoint.pt", weights_only=False)
    assert stored["counters"]["frames"] == 96 and stored["counters"]["evaluated"] == 0  # saved, then evaluated
    assert not is_finished(run_dir)  # trained to the budget, its final evaluation not logged
    with pytest.raises(ConfigError, match="already holds a run"):
        recipe.main(config(f"run_dir={run_dir}", *SMALL))
    monkeypatch.setattr(recipe, "evaluate", fake_evaluate())
    recipe.main(config(f"run_dir={run_dir}", "resume=true", "eval.episodes=2", *SMALL))  # eval settings may change
    assert (run_dir / "scalars" / "eval" / "return_train.csv").read_text() == "96,1.0\n"
    assert [p.name for p in run_dir.glob("buffer-*")] == ["buffer-000002"] and is_finished(run_dir)
    # resumed again, the finished evaluation is not redone, and a longer budget goes on from 96 frames
    recipe.main(config(f"run_dir={run_dir}", "resume=true", "collect.frames=104", *SMALL))
    assert torch.load(run_dir / "checkpoint.pt", weights_only=False)["counters"]["frames"] == 104
    assert (run_dir / "scalars" / "eval" / "return_train.csv").read_text() == "96,1.0\n104,1.0\n"
    assert is_finished(run_dir)  # at the longer budget's end


@pytest.mark.slow
def test_recipe_same_seed_same_run_with_prefetch_and_resume_continues_the_stream(tmp_path, monkeypatch):
    recipe = load_recipe()
    monkeypatch.setattr(recipe, "evaluate", fake_evaluate())
    every_update = [*SMALL, "buffer.prefetch=2", "logger.log_every=1"]
    states = []
    for name in ("a", "b"):
        recipe.main(config(f"run_dir={tmp_path / name}", *every_update))
        states.append(torch.load(tmp_path / name / "checkpoint.pt", weights_only=False)["agent"]["modules"])
    assert all(torch.equal(states[0][k], states[1][k]) for k in states[0])
    # killed right after its checkpoint at 48 frames (update 1), then resumed: updates 2 and 3 draw the batches
    # the uninterrupted run drew (queued before the save) with the same weights and RNG: equal losses
    save_run = recipe.save_run

    def save_then_die(*args, **kwargs):
        save_run(*args, **kwargs)
        raise Killed

    monkeypatch.setattr(recipe, "save_run", save_then_die)
    with pytest.raises(Killed):
        recipe.main(config(f"run_dir={tmp_path / 'c'}", *every_update))
    monkeypatch.setattr(recipe, "save_run", save_run)
    recipe.main(config(f"run_dir={tmp_path / 'c'}", "resume=true", *every_update))
    losses = [(tmp_path / r / "scalars" / "train" / "loss_qvalue.csv").read_text().split()[:3] for r in "ac"]
    assert [line.split(",")[0] for line in losses[0]] == ["48", "56", "64"]
    assert losses[0] == losses[1]


@pytest.mark.slow
def test_evaluating_and_probing_mid_run_leave_the_training_as_it_was(tmp_path, monkeypatch):
    """Runs are compared across evaluation settings (the diagnostic's looks and probe against the study's none), so
    an evaluation's episodes and the probe must draw none of the random numbers the training draws."""
    recipe = load_recipe()
    mid_run = [*SMALL, "algo=svea", "eval.every_frames=48"]  # evaluated at 48 frames, updates after it
    evaluated, plain = tmp_path / "evaluated", tmp_path / "plain"
    recipe.main(config(f"run_dir={evaluated}", *mid_run, "eval.looks=[color_hard]", "eval.probe_steps=4"))
    assert (evaluated / "scalars" / "eval" / "return_color_hard.csv").read_text().startswith("48,")
    assert (evaluated / "scalars" / "probe" / "ratio_own.csv").read_text().startswith("48,")
    monkeypatch.setattr(recipe, "evaluate", fake_evaluate())
    recipe.main(config(f"run_dir={plain}", *mid_run, "eval.probe_steps=0"))
    states = [torch.load(d / "checkpoint.pt", weights_only=False)["agent"]["modules"] for d in (evaluated, plain)]
    assert states[0].keys() == states[1].keys()
    assert all(torch.equal(states[0][k], states[1][k]) for k in states[0])


def test_recipe_stops_on_nan_actions_keeping_the_last_good_checkpoint(tmp_path, monkeypatch):
    recipe = load_recipe()
    monkeypatch.setattr(recipe, "evaluate", fake_evaluate())
    run_dir = tmp_path / "run"
    lrs = ["agent.actor_lr=1e12", "agent.critic_lr=1e12", "agent.alpha_lr=1e12", "collect.seed_frames=56"]
    with pytest.raises(DivergenceError, match="non-finite action .* after update 1"):
        recipe.main(config(f"run_dir={run_dir}", "augment.pool_size=8", *lrs))
    stored = torch.load(run_dir / "checkpoint.pt", weights_only=False)
    assert stored["counters"]["updates"] == 0  # the checkpoint at 48 frames, before the update that diverged
    assert all(torch.isfinite(v).all() for v in stored["agent"]["modules"].values() if v.is_floating_point())
