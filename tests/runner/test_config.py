"""The config schema (torchrl_pqda/runner/config.py): one place for every field's type, default, rule and resume rule."""

import dataclasses
from pathlib import Path

import pytest
import yaml
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from torchrl_pqda.agents import SACConfig
from torchrl_pqda.runner.config import (
    AGENT_DEFAULTS,
    AgentConfig,
    at_least,
    checked_fields,
    compose,
    one_of,
    preset_of,
    resume_safe_fields,
    within,
)
from torchrl_pqda.runner.config_checks import ConfigError, check_resume, validate_config

ROOT = Path(__file__).resolve().parents[2]
PRESETS = sorted(p.stem for p in (ROOT / "configs" / "algo").glob("*.yaml"))


def test_the_agent_section_is_sacconfig_with_the_recipes_defaults():
    fields = {f.name: f for f in dataclasses.fields(AgentConfig)}
    expected = {f.name for f in dataclasses.fields(SACConfig)} - {"views", "precision"} | {"aug_view"}
    assert set(fields) == expected
    agent, sac = AgentConfig(), SACConfig()
    for name in set(fields) - {"aug_view"} - set(AGENT_DEFAULTS):
        value = getattr(sac, name)
        assert getattr(agent, name) == (list(value) if isinstance(value, tuple) else value), name
    assert agent.channels_last is True
    # a Literal of SACConfig becomes a rule naming its values
    with pytest.raises(ConfigError, match=r"agent.reduce_heads='median': expected one of \['mean', 'sum', 'min'\]"):
        validate_config(compose("budget=smoke", "agent.reduce_heads=median"))


def test_an_unknown_field_or_a_wrong_type_fails_at_composition_naming_it():
    with pytest.raises(ConfigCompositionException, match="agent.lmbda"):
        compose("agent.lmbda=heavy")
    with pytest.raises(ConfigCompositionException, match="agent.lmdba"):
        compose("agent.lmdba=1")  # a typo is not a new field
    with pytest.raises(ConfigCompositionException, match="budget.frames"):
        compose("budget.frames=100")  # the budget sets final keys: collect.frames


@pytest.mark.parametrize("preset", PRESETS)
def test_a_preset_is_a_file_of_final_keys_named_as_it(preset):
    text = (ROOT / "configs" / "algo" / f"{preset}.yaml").read_text()
    assert text.startswith("# @package _global_\n")
    assert "oc.select" not in text
    assert compose(f"algo={preset}").preset == preset


def test_every_group_file_sets_final_keys_without_fallbacks():
    for path in sorted((ROOT / "configs").glob("*/*.yaml")):
        if path.parent.name in ("algo", "task", "budget"):
            text = path.read_text()
            assert text.startswith("# @package _global_\n") and "oc.select" not in text, path
    assert "oc.select" not in (ROOT / "configs" / "config.yaml").read_text()


def test_budgets_and_tasks_set_what_the_schema_leaves_open():
    cfg = compose("algo=soda", "budget=paper", "task=finger-spin")
    assert (cfg.env.action_repeat, cfg.collect.frames, cfg.collect.seed_frames) == (2, 1_000_000, 2000)
    assert (cfg.agent.batch_size, cfg.buffer.batch_size) == (128, 256)  # SODA's term reads twice SAC's batch
    assert cfg.method.kinds.smg.mask_ratio == 0.064 and compose("task=walker-walk").method.kinds.smg.mask_ratio == 0.06
    assert compose("agent.batch_size=32").buffer.batch_size == 32  # one knob for the batch
    assert compose().run_dir == "runs/pqda-cartpole-swingup-s0"


def test_the_rules_read_as_the_messages_say():
    assert at_least(1).test(1) and not at_least(1).test(0) and not at_least(1).test(True)
    assert at_least(0, optional=True).test(None) and not at_least(0).test(None)
    assert within(0.0, 1.0, low_open=True).test(1.0) and not within(0.0, 1.0, low_open=True).test(0.0)
    assert not within(0.0).test(float("inf")) and within(0.0).describe() == "a finite number in [0.0, inf)"
    assert one_of(lambda: ("a", "b")).describe() == "one of ['a', 'b']"
    rules = checked_fields()
    assert {"env.task", "collect.frames", "agent.lmbda", "agent.consistency", "augment.motion"} <= set(rules)


def test_the_resume_safe_fields_come_from_the_schema():
    safe = resume_safe_fields()
    assert {"eval.", "logger.", "checkpoint.", "checks.", "collect.frames", "buffer.capacity", "threads",
            "agent.channels_last", "agent.compile", "precision"} <= set(safe)
    assert not {"agent.lmbda", "seed", "preset", "buffer.batch_size", "agent.batch_size", "env.task"} & set(safe)


@pytest.mark.parametrize("preset", ["pqda", "sac", "svea"])
def test_a_run_saved_before_the_schema_resumes_with_the_new_names(preset):
    """The study's runs stored algo.*/budget.*/task.* and agent.batch_size=null: the same run in the new fields
    is the same run, and a real change is still refused."""
    stored = yaml.safe_load((ROOT / "results" / "study" / "logs" / f"{preset}-s0" / "config.yaml").read_text())
    assert preset_of(stored) == preset
    same = compose(f"algo={preset}", "collect.frames=100000", f"run_dir=runs/study/{preset}-s0")
    check_resume(stored, same)
    with pytest.raises(ConfigError, match=r"agent.batch_size=64, now agent.batch_size=32"):
        check_resume(stored, compose(f"algo={preset}", "collect.frames=100000", "agent.batch_size=32"))


def test_preset_of_reads_both_schemas():
    assert preset_of(OmegaConf.to_container(compose("algo=drq"))) == "drq"
    assert preset_of({"algo": {"name": "svea"}}) == "svea" and preset_of({}) is None
