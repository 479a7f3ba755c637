"""recipes/diagnostic.sh: one study run per variant and seed, each with its overrides, every config valid."""

import os
import subprocess
import sys
from pathlib import Path

from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.config_checks import validate_config

ROOT = Path(__file__).parents[2]
SCRIPT = ROOT / "recipes" / "diagnostic.sh"


def test_every_variant_runs_its_preset_with_its_overrides_and_a_valid_config(tmp_path):
    fake = tmp_path / "python"  # stands in for the interpreter: records the recipe's command line
    fake.write_text('#!/usr/bin/env bash\nprintf "%s\\n" "$@" > "$(dirname "$0")/args-$(date +%s%N)-$$"\n')
    fake.chmod(0o755)
    env = {**os.environ, "PY": str(fake), "SEEDS": "0 1", "JOBS": "2", "DMCGB_ROOT": str(tmp_path / "dmcgb"),
           "DIAG_OUT": str(tmp_path / "diag"), "VARIANTS": "drq per_frame_sum_policy video"}
    subprocess.run(["bash", str(SCRIPT)], env=env, check=True, capture_output=True)
    calls = [p.read_text().split("\n")[:-1] for p in tmp_path.glob("args-*")]
    assert len(calls) == 6  # 3 variants x 2 seeds
    by_dir = {next(a for a in c if a.startswith("run_dir=")).split("/diag/")[1]: c for c in calls}
    assert sorted(by_dir) == ["drq/drq-s0", "drq/drq-s1", "per_frame_sum_policy/pqda-s0",
                              "per_frame_sum_policy/pqda-s1", "video/pqda-s0", "video/pqda-s1"]
    policy = by_dir["per_frame_sum_policy/pqda-s1"]
    assert {"algo=pqda", "seed=1", "augment.motion=per_frame", "agent.reduce_heads=sum", "agent.clean_action=policy",
            "eval.looks=[video_hard]", f"eval.dmcgb_root={tmp_path / 'dmcgb'}"} <= set(policy)
    assert f"augment.background={tmp_path / 'dmcgb'}/video_easy" in by_dir["video/pqda-s0"]
    for call in calls:
        overrides = [a for a in call[1:] if not a.startswith(("augment.background=", "run_dir=", "resume="))]
        validate_config(compose(*overrides))  # background folders: checked at preflight


def test_list_names_every_variant_and_an_unknown_one_is_refused():
    listed = subprocess.run(["bash", str(SCRIPT), "--list"], check=True, capture_output=True, text=True).stdout
    assert listed.split()[0] == "drq" and "per_frame_sum_policy" in listed and "svea_per_frame" in listed
    proc = subprocess.run(["bash", str(SCRIPT)], env={**os.environ, "VARIANTS": "nope"}, capture_output=True,
                          text=True, check=False)
    assert proc.returncode == 2 and "unknown variant nope" in proc.stderr


def test_report_refuses_another_run_of_a_kept_name_unless_forced(tmp_path):
    def write_run(start: str) -> None:  # an unfinished run (not evaluated): the report keeps its logs only
        run_dir = tmp_path / "diag" / "pan" / "pqda-s1"
        (run_dir / "hydra" / ".hydra").mkdir(parents=True, exist_ok=True)
        (run_dir / "hydra" / ".hydra" / "config.yaml").write_text("algo:\n  name: pqda\nseed: 1\ncollect:\n  frames: 8000\n")
        (run_dir / "scalars" / "eval").mkdir(parents=True, exist_ok=True)
        (run_dir / "scalars" / "eval" / "return_train.csv").write_text("4000,100.5\n")
        run_dir.with_name("pqda-s1.log").write_text(f"{start} start runs/diag/pan/pqda-s1 resume=false\n")

    env = {**os.environ, "PY": sys.executable, "REPORT": str(tmp_path / "kept")}
    report = ["bash", str(SCRIPT), "--report", str(tmp_path / "diag")]
    write_run("2026-12-24T10:00:00Z")
    subprocess.run(report, env=env, check=True, capture_output=True)
    write_run("2026-12-25T10:00:00Z")  # the same name, started again from zero
    refused = subprocess.run(report, env=env, capture_output=True, text=True, check=False)
    assert refused.returncode != 0 and "another run of the same name" in refused.stderr
    assert "2026-12-24T10" in (tmp_path / "kept" / "pan" / "pqda-s1.log").read_text()
    subprocess.run(report, env={**env, "FORCE": "1"}, check=True, capture_output=True)
    assert "2026-12-25T10" in (tmp_path / "kept" / "pan" / "pqda-s1.log").read_text()
