"""The invariance probe: its ratio's definition, its views, and the recipe's config building it."""

import math
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from torchrl_pqda.evaluation import mode_env_factory
from torchrl_pqda.evaluation.probe import InvarianceProbe, ProbeRollouts, invariance_ratio, make_probe
from torchrl_pqda.evaluation.sources import EvalSources
from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.config_checks import ConfigError, validate_config
from torchrl_pqda.runner.factories import make_agent, make_train_env

ROOT = Path(__file__).resolve().parents[2]


def config(*overrides):
    cfg = compose("budget=smoke", "augment.pool_size=8", "env.image_size=32", *overrides)
    return OmegaConf.to_container(cfg, resolve=True)


def test_ratio_is_zero_for_the_same_features_and_scale_free():
    g = torch.Generator().manual_seed(0)
    clean = torch.randn(50, 6, generator=g)
    assert invariance_ratio(clean, clean) == 0.0
    noise = 0.1 * torch.randn(50, 6, generator=g)
    small = invariance_ratio(clean, clean + noise, torch.Generator().manual_seed(1))
    assert 0 < small < 0.2
    scaled = invariance_ratio(10 * clean, 10 * (clean + noise), torch.Generator().manual_seed(1))
    assert scaled == pytest.approx(small, rel=1e-5)  # a rescaled encoder reads the same
    with pytest.raises(ValueError, match=r"\(50, 6\)"):
        invariance_ratio(clean, clean[:10])


def test_probe_of_a_pqda_run_reads_every_view_on_the_same_states():
    cfg = config("algo=pqda", "eval.looks=[color_hard,video_hard]", "eval.probe_steps=6")
    sources = EvalSources()
    probe = make_probe(cfg, sources, mode_env_factory(cfg["env"], sources=sources)).probes[0]
    assert probe.views == ["own", "still", "moving", "color_hard", "video_hard"]
    assert probe.pasted["moving"].motion == "pan"  # the embedded test source is still photographs
    agent = make_agent(cfg, make_train_env(cfg))
    frames = probe.frames(agent.policy)
    clean = frames["clean"]
    assert clean.shape == (6, 9, 32, 32)
    for view in probe.views:  # each view shows the same states: it differs from the clean frames, not in shape
        assert frames[view].shape == clean.shape and not torch.equal(frames[view], clean), view
    out = probe(agent.policy)
    assert set(out) == {f"{k}_{v}" for k in ("ratio", "action_gap") for v in probe.views}
    assert all(math.isfinite(v) and v >= 0 for v in out.values())


def test_probe_is_off_at_zero_steps_and_refuses_one():
    assert make_probe(config("eval.probe_steps=0"), EvalSources(), None) is None
    with pytest.raises(ValueError, match="steps"):
        InvarianceProbe(None, None, steps=1)


def test_probe_rollouts_read_consecutive_env_seeds_and_log_their_mean():
    cfg = config("algo=pqda", "eval.looks=[video_hard]", "eval.probe_steps=4", "eval.probe_rollouts=2")
    sources = EvalSources()
    make_eval_env = mode_env_factory(cfg["env"], sources=sources)
    probes = make_probe(cfg, sources, make_eval_env)
    first = cfg["seed"] + cfg["eval"]["seed_offset"]
    assert probes.seeds == [first, first + 1]
    agent = make_agent(cfg, make_train_env(cfg))
    each = probes.per_rollout(agent.policy)
    for k, values in enumerate(each):  # rollout k is the probe of a config whose eval seed is k further on
        alone = config("algo=pqda", "eval.looks=[video_hard]", "eval.probe_steps=4",
                       f"eval.seed_offset={cfg['eval']['seed_offset'] + k}")
        assert make_probe(alone, sources, make_eval_env)(agent.policy) == pytest.approx(values, rel=1e-6)
    assert each[0] != each[1]  # another initial state (and clip): other values
    mean = make_probe(cfg, sources, make_eval_env)(agent.policy)  # afresh: a probe's random views move on each call
    assert mean == pytest.approx({key: (each[0][key] + each[1][key]) / 2 for key in each[0]}, rel=1e-6)
    with pytest.raises(ConfigError, match=r"eval.probe_rollouts=0: expected an integer >= 1"):
        validate_config(compose("budget=smoke", "eval.probe_rollouts=0"))


def test_probe_rollouts_need_probes_of_the_same_views():
    with pytest.raises(ValueError, match="at least one probe, got none"):
        ProbeRollouts([])
    with pytest.raises(ValueError, match=r"same views, got \[\[\], \['video_hard'\]\]"):
        ProbeRollouts([InvarianceProbe(None, None), InvarianceProbe(None, None, looks=["video_hard"], seed=1)])
