"""recipes/study.sh: one recipe command per preset and seed, EXTRA's overrides after the study's own."""

import os
import subprocess
from pathlib import Path

SCRIPT = Path(__file__).parents[2] / "recipes" / "study.sh"


def test_extra_overrides_reach_every_run_last(tmp_path):
    fake = tmp_path / "python"  # stands in for the interpreter: records the recipe's command line
    fake.write_text('#!/usr/bin/env bash\nprintf "%s\\n" "$@" > "$(dirname "$0")/args-$(date +%s%N)"\n')
    fake.chmod(0o755)
    env = {**os.environ, "PY": str(fake), "FRAMES": "40000", "PRESETS": "sac pqda", "SEEDS": "1",
           "OUT": str(tmp_path / "out"), "EXTRA": "precision=fp32 eval.looks=[train]"}
    subprocess.run(["bash", str(SCRIPT)], env=env, check=True, cwd=tmp_path, capture_output=True)
    calls = [p.read_text().split("\n")[:-1] for p in sorted(tmp_path.glob("args-*"))]
    assert sorted(c[2] for c in calls) == ["algo=pqda", "algo=sac"]
    for c in calls:
        assert c[0] == "recipes/pqda_sac.py" and "collect.frames=40000" in c and "seed=1" in c
        assert c[-2:] == ["precision=fp32", "eval.looks=[train]"]
        assert "threads=1" in c  # THREADS' default: two runs on two cores
    assert sorted(p.name for p in (tmp_path / "out").glob("*.finished")) == ["pqda-s1.finished", "sac-s1.finished"]


def test_a_failed_run_is_said_on_screen_and_in_the_exit_status(tmp_path):
    """Before: the script exited 0 with nothing on screen, its log saying to rerun (which cannot fix a config
    error)."""
    fake = tmp_path / "python"  # a recipe that fails at once, as a config error does
    fake.write_text('#!/usr/bin/env bash\necho "ConfigError: agent.lmbda=-1: expected a number >= 0" >&2\nexit 1\n')
    fake.chmod(0o755)
    env = {**os.environ, "PY": str(fake), "PRESETS": "sac", "SEEDS": "0", "OUT": str(tmp_path / "out")}
    proc = subprocess.run(["bash", str(SCRIPT)], env=env, cwd=tmp_path, capture_output=True, text=True, check=False)
    assert proc.returncode != 0
    assert "sac-s0 failed (exit 1)" in proc.stderr and "ConfigError: agent.lmbda=-1" in proc.stderr
    assert not (tmp_path / "out" / "sac-s0.finished").exists()


def test_threads_sets_each_runs_torch_threads(tmp_path):
    fake = tmp_path / "python"
    fake.write_text('#!/usr/bin/env bash\nprintf "%s\\n" "$@" > "$(dirname "$0")/args"\n')
    fake.chmod(0o755)
    env = {**os.environ, "PY": str(fake), "PRESETS": "drq", "SEEDS": "0", "JOBS": "1", "THREADS": "2",
           "OUT": str(tmp_path / "out")}
    subprocess.run(["bash", str(SCRIPT)], env=env, check=True, cwd=tmp_path, capture_output=True)
    args = (tmp_path / "args").read_text().split("\n")
    assert "threads=2" in args and "threads=1" not in args
