"""Sweeps on hydra's launchers: joblib runs jobs in parallel into their own run dirs, submitit's path runs, the
SLURM settings compose, a run dir is one job's, and the aggregation reads a sweep's own logs."""

import json
import os
import runpy
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import yaml

from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.reporting import make_logger
from torchrl_pqda.runner.sweep import SweepJob, claim_run_dir

ROOT = Path(__file__).resolve().parents[2]
RECIPE = str(ROOT / "recipes" / "pqda_sac.py")
# the smoke budget's 12 agent steps and 7 updates, with 10-step episodes (action repeat 100: an evaluation renders 10
# frames, not cartpole's 125) and an evaluation at 600 and 1200 frames: two points of a learning curve
SMOKE = ["budget=smoke", "env.action_repeat=100", "collect.frames=1200", "collect.seed_frames=600",
         "eval.every_frames=600", "checkpoint.every_frames=1200", "checkpoint.save_buffer=false",
         "augment.pool_size=16", "env.image_size=32"]


def sweep(tmp_path, *overrides):
    env = {**os.environ, "MUJOCO_GL": "egl", "RL_WARNINGS": "False", "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, RECIPE, "-m", *SMOKE, f"run_dir={tmp_path}/runs/${{preset}}-${{env.task}}-s${{seed}}",
           f"hydra.sweep.dir={tmp_path}/multirun", *overrides]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    return proc


@pytest.mark.slow
def test_joblib_sweep_of_2_seeds_x_2_presets_feeds_the_aggregate_table(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_joblib_launcher")
    sweep(tmp_path, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "threads=null", "seed=0,1", "algo=sac,pqda")
    runs = sorted((tmp_path / "runs").iterdir())
    assert [r.name for r in runs] == [f"{p}-cartpole-swingup-s{s}" for p in ("pqda", "sac") for s in (0, 1)]
    assert sorted(json.loads((r / "sweep_job.json").read_text())["num"] for r in runs) == [0, 1, 2, 3]
    for r in runs:  # threads=null: the 2 parallel jobs share the cores
        assert yaml.safe_load((r / "config.yaml").read_text())["threads"] == max(1, (os.cpu_count() or 1) // 2)
        assert (r / "checkpoint.pt").is_file()

    main = runpy.run_path(str(ROOT / "recipes" / "aggregate.py"))["main"]
    out = tmp_path / "aggregate"
    result = main([str(tmp_path / "runs"), "--out", str(out), "--reps", "1000", "--curve-reps", "200"])
    final = {(r["preset"], r["mode"]): r for r in result["final"] if r["source"] == "last_eval"}
    assert set(final) == {("sac", "train"), ("pqda", "train")}
    assert all(r["seeds"] == 2 and r["ci_low"] <= r["iqm"] <= r["ci_high"] for r in final.values())
    assert {(c["preset"], c["frames"], c["seeds"]) for c in result["curves"]} == {
        (p, f, 2) for p in ("sac", "pqda") for f in (600, 1200)}
    summary = (out / "summary.md").read_text()
    assert "| cartpole-swingup | pqda |" in summary and "| cartpole-swingup | sac |" in summary
    assert (out / "curves.png").stat().st_size > 10_000


@pytest.mark.slow
def test_submitit_launcher_runs_a_job_with_the_local_executor(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep(tmp_path, "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10", "seed=3", "algo=sac")
    run = tmp_path / "runs" / "sac-cartpole-swingup-s3"
    assert (run / "checkpoint.pt").is_file() and (run / "scalars" / "eval" / "return_train.csv").is_file()
    (log,) = (tmp_path / "multirun" / ".submitit").glob("*/*_0_log.out")
    assert "Job completed successfully" in log.read_text()


def test_slurm_launcher_settings_compose():
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    cfg = compose("hydra/launcher=slurm", "hydra.launcher.partition=gpu", return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("submitit_launcher.SlurmLauncher")
    assert (launcher.partition, launcher.gpus_per_node, launcher.timeout_min) == ("gpu", 1, 720)


def test_a_run_dir_is_one_jobs():
    import tempfile

    run_dir = Path(tempfile.mkdtemp()) / "sac-cartpole-swingup-s0"
    job = SweepJob(sweep_dir="/sweeps/a", num=0, overrides=["seed=0"], n_jobs=2)
    claim_run_dir(run_dir, job)
    claim_run_dir(run_dir, job)  # the same job again (a requeue): fine
    with pytest.raises(FileExistsError, match=r"job 0's of this sweep \(\['seed=0'\]\); job 1"):
        claim_run_dir(run_dir, SweepJob(job, num=1, overrides=["agent.lmbda=0.5"]))
    claim_run_dir(run_dir, SweepJob(job, sweep_dir="/sweeps/b", num=1))  # a later sweep may reuse it
    assert json.loads((run_dir / "sweep_job.json").read_text())["sweep_dir"] == "/sweeps/b"
    assert list(run_dir.iterdir()) == [run_dir / "sweep_job.json"]  # no temporary file left


def test_wandb_run_per_job_is_named_and_grouped(monkeypatch, tmp_path):
    from torchrl.record import loggers

    calls = []
    monkeypatch.setattr(loggers, "get_logger", lambda *a, **kw: calls.append((a, kw)))
    make_logger("wandb", tmp_path / "sac-cartpole-swingup-s1", "proj", {"seed": 1}, group="sac-cartpole-swingup")
    ((args, kwargs),) = calls
    assert args == ("wandb",) and kwargs["experiment_name"] == "sac-cartpole-swingup-s1"
    assert kwargs["logger_name"] == str(tmp_path / "sac-cartpole-swingup-s1")  # wandb's files in the run dir
    assert kwargs["wandb_kwargs"] == {"project": "proj", "config": {"seed": 1}, "group": "sac-cartpole-swingup"}


@pytest.mark.slow
def test_submitit_requeues_a_preempted_job_and_the_job_resumes_its_checkpoint(tmp_path):
    """SIGUSR2 (submitit's preemption signal) mid-run: the recipe saves, hands the signal on to submitit, which
    requeues the job (the local executor starts it again); resume=auto continues the checkpoint to the end."""
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    env = {**os.environ, "MUJOCO_GL": "egl", "RL_WARNINGS": "False", "PYTHONPATH": str(ROOT)}
    run = tmp_path / "runs" / "sac-cartpole-swingup-s3"
    cmd = [sys.executable, RECIPE, "-m", *SMOKE, "collect.frames=6000", "checkpoint.every_frames=600",
           "eval.every_frames=6000", f"run_dir={run}", f"hydra.sweep.dir={tmp_path}/multirun",
           "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10", "seed=3", "algo=sac", "resume=auto"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 300
        while not (run / "checkpoint.pt").is_file() and proc.poll() is None and time.time() < deadline:
            time.sleep(0.1)
        task = subprocess.run(["pgrep", "-f", f"submitit.core._submit.*{tmp_path}"], capture_output=True, text=True,
                              check=True)
        os.kill(int(task.stdout.split()[0]), signal.SIGUSR2)  # the job's task process, as SLURM would signal it
        out, err = proc.communicate(timeout=600)
    finally:
        proc.kill()
    assert proc.returncode == 0, out[-2000:] + err[-3000:]
    (log,) = (tmp_path / "multirun" / ".submitit").glob("*/*_0_log.out")
    text = log.read_text()
    assert "SIGUSR2: stopped at" in text and "resume=true continues it" in text  # the recipe saved and said so
    assert text.count("precision=") == 2 and "done: 6000 frames" in text  # started again, finished the budget
    counters = torch.load(run / "checkpoint.pt", weights_only=False)["counters"]
    assert counters["frames"] == 6000
