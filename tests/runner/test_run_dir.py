"""One run per run_dir, a run stopped before its first checkpoint starts again, a signal saves and exits."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from torchrl_pqda.runner.run_dir import LOCK, PREEMPTED_EXIT, hold_run_dir, restart_unsaved_run

ROOT = Path(__file__).resolve().parents[2]


def test_a_live_process_holds_its_run_dir_and_a_dead_ones_lock_is_taken_over(tmp_path):
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (tmp_path / LOCK).write_text(json.dumps({"pid": other.pid, "host": socket.gethostname()}))
        with pytest.raises(FileExistsError, match=f"in use by process {other.pid}"):
            hold_run_dir(tmp_path)
    finally:
        other.kill()
        other.wait()
    path = hold_run_dir(tmp_path)  # its process is gone: the stale lock is replaced
    assert json.loads(path.read_text())["pid"] == os.getpid()


def test_only_a_run_that_never_checkpointed_is_cleared(tmp_path):
    stopped = tmp_path / "stopped"
    (stopped / "scalars" / "train").mkdir(parents=True)
    (stopped / "config.yaml").write_text("seed: 0\n")
    (stopped / "hydra").mkdir()
    assert restart_unsaved_run(stopped) == ["config.yaml", "scalars"]
    assert sorted(p.name for p in stopped.iterdir()) == ["hydra"]
    saved = tmp_path / "saved"  # a checkpoint: resume=true continues it, nothing is removed
    saved.mkdir()
    (saved / "config.yaml").write_text("seed: 0\n")
    (saved / "checkpoint.pt").write_bytes(b"")
    assert restart_unsaved_run(saved) == [] and (saved / "config.yaml").exists()
    mine = tmp_path / "mine"  # a folder with a file the recipe never writes is left alone
    mine.mkdir()
    (mine / "config.yaml").write_text("seed: 0\n")
    (mine / "notes.txt").write_text("mine")
    assert restart_unsaved_run(mine) == [] and (mine / "notes.txt").exists()
    killed = tmp_path / "killed"  # killed during its first save: the save's temporary files go too
    (killed / "buffer-000001.4242.tmp").mkdir(parents=True)
    (killed / "config.yaml").write_text("seed: 0\n")
    (killed / "checkpoint.pt.4242.tmp").write_bytes(b"half")
    assert restart_unsaved_run(killed) == ["buffer-000001.4242.tmp", "checkpoint.pt.4242.tmp", "config.yaml"]


def test_two_processes_saving_one_checkpoint_never_share_a_temporary_file(tmp_path):
    code = "import sys; from torchrl_pqda.runner.run_dir import temporary_name; print(temporary_name(sys.argv[1]))"
    names = {subprocess.run([sys.executable, "-c", code, str(tmp_path / "checkpoint.pt")], capture_output=True,
                            text=True, check=True).stdout.strip() for _ in range(2)}
    assert len(names) == 2 and all(n.endswith(".tmp") and "checkpoint.pt." in n for n in names)


def _recipe(run_dir, *overrides, **kw):
    env = {**os.environ, "MUJOCO_GL": "egl", "RL_WARNINGS": "False"}
    cmd = [sys.executable, str(ROOT / "recipes" / "pqda_sac.py"), "budget=smoke", "algo=sac", f"run_dir={run_dir}",
           "augment.pool_size=8", "eval.probe_steps=0", *overrides]
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)


@pytest.mark.slow
def test_a_run_stopped_before_its_first_checkpoint_resumes_from_nothing(tmp_path):
    run_dir = tmp_path / "run"
    (run_dir / "scalars" / "train").mkdir(parents=True)  # what a Ctrl-C before the first checkpoint leaves
    (run_dir / "config.yaml").write_text("seed: 0\n")
    out, err = _recipe(run_dir, "resume=true").communicate(timeout=300)
    assert "stopped before its first checkpoint: starting it again from frame 0" in out.decode(), err.decode()[-2000:]
    assert "done: 96 frames" in out.decode()


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_saves_a_checkpoint_prints_one_line_and_exits_to_be_resumed(tmp_path, sig):
    """What SLURM (SIGTERM) and Ctrl-C (SIGINT) did before: exit 143 / a traceback, nothing saved, the scratch
    folder left behind."""
    run_dir = tmp_path / "run"
    proc = _recipe(run_dir, "collect.frames=40000", "checkpoint.every_frames=40000", "eval.every_frames=40000")
    seen, t0 = b"", time.time()
    while b"frame" not in seen and time.time() - t0 < 120:  # the progress bar: the loop has started
        seen += os.read(proc.stderr.fileno(), 4096)
    time.sleep(1.0)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == PREEMPTED_EXIT, err.decode()[-2000:]
    lines = [line for line in out.decode().splitlines() if signal.Signals(sig).name in line]
    assert len(lines) == 1 and "resume=true continues it" in lines[0]
    assert b"Traceback" not in err
    frames = torch.load(run_dir / "checkpoint.pt", weights_only=False)["counters"]["frames"]
    assert 0 < frames < 40000
    assert not (run_dir / "buffer_scratch").exists()  # cleaned as at a normal exit
    assert not (run_dir / LOCK).exists()


def test_a_missing_logger_extra_is_refused_before_the_run_folder_is_written(tmp_path, monkeypatch):
    import importlib.util

    from torchrl_pqda.runner.config import compose
    from torchrl_pqda.runner.config_checks import ConfigError, validate_config

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "wandb" else real(name, *a))
    cfg = compose("budget=smoke", "logger.backend=wandb", f"run_dir={tmp_path / 'run'}")
    with pytest.raises(ConfigError, match=r"pip install 'torchrl-pqda\[wandb\]'"):
        validate_config(cfg)
    assert not (tmp_path / "run").exists()


def test_a_signal_is_handed_on_to_the_schedulers_handler_after_the_checkpoint():
    """submitit's job handler requeues on its preemption signal (SIGUSR2): the loop's handler must not swallow it."""
    from torchrl_pqda.runner.run_dir import Preemption

    seen = []
    before = signal.signal(signal.SIGUSR2, lambda signum, frame: seen.append(signum))
    before_int = signal.signal(signal.SIGINT, lambda signum, frame: seen.append(signum))  # as torchrl's cleanup is
    try:
        with Preemption() as stop:
            signal.raise_signal(signal.SIGUSR2)
            assert stop.wait(timeout=10) == "SIGUSR2" and seen == []  # held while the checkpoint is saved
        stop.hand_on()
        assert seen == [signal.SIGUSR2]
        with Preemption() as ctrl_c:
            signal.raise_signal(signal.SIGINT)
            assert ctrl_c.wait(timeout=10) == "SIGINT"  # handled inside the block, never by Python's own
        ctrl_c.hand_on()  # SIGINT's previous handler is never called: it would end the process
        assert seen == [signal.SIGUSR2]
    finally:
        signal.signal(signal.SIGUSR2, before)
        signal.signal(signal.SIGINT, before_int)


@pytest.mark.slow
def test_resume_auto_starts_a_new_run_and_continues_a_checkpointed_one(tmp_path):
    """What a requeued SLURM job runs: the same command line, so resume=auto decides from the run_dir."""
    run_dir = tmp_path / "run"
    out, err = _recipe(run_dir, "resume=auto").communicate(timeout=300)
    assert "done: 96 frames" in out.decode(), err.decode()[-2000:]
    out, err = _recipe(run_dir, "resume=auto", "collect.frames=160").communicate(timeout=300)
    assert "done: 160 frames" in out.decode(), err.decode()[-2000:]
