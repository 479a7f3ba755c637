"""One run per ``run_dir``, a run that never checkpointed starts again, and a signal ends a run with a checkpoint.

- :func:`hold_run_dir`: an atomic claim (``run_dir/run.lock``, created exclusively, naming the process) taken
  before anything is written; a second process on the same ``run_dir`` is refused while the first lives, and a
  lock whose process has died is taken over.
- :func:`restart_unsaved_run`: a run stopped before its first checkpoint (a Ctrl-C, a missing extra, a bad path)
  left only its config and logs; a new start or ``resume=true`` there starts it again from frame 0, replacing
  those files, instead of refusing both.
- :class:`Preemption`: SIGTERM (SLURM / submitit before a time limit), SIGUSR1 / SIGUSR2 (requeue signals) and
  SIGINT (Ctrl-C) set a flag that the training loop reads at its next safe point (after a collected step): it
  saves the usual checkpoint pair, prints one line, hands a requeue signal (SIGUSR1/2) on to the handler it had
  before (submitit's requeue; with ``resume=auto`` the requeued job continues the checkpoint) and exits with
  :data:`PREEMPTED_EXIT`.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import shutil
import signal
import socket
import time
from pathlib import Path

__all__ = ["PREEMPTED_EXIT", "RUN_OUTPUTS", "Preemption", "hold_run_dir", "restart_unsaved_run", "temporary_name"]

LOCK = "run.lock"
#: exit status of a run stopped by a signal after saving its checkpoint: sysexits' EX_TEMPFAIL ("try again"),
#: apart from 0 (finished) and 1 (failed), so a job script can requeue on it
PREEMPTED_EXIT = 75
#: what the recipe writes into a run_dir before its first checkpoint (all a stopped run can leave)
RUN_OUTPUTS = ("config.yaml", "scalars", "texts", "videos", "buffer_scratch", "wandb", "hydra", ".hydra",
               "sweep_job.json", "evaluated.json")


def temporary_name(path: str | os.PathLike) -> Path:
    """Where an atomic write of ``path`` goes before its rename: ``<name>.<pid>.tmp`` beside it, its own for each
    process, so two writers never write into one temporary file (the rename still decides who wins).

    Examples:
        >>> temporary_name("runs/a/checkpoint.pt").name == f"checkpoint.pt.{os.getpid()}.tmp"
        True
    """
    path = Path(path)
    return path.with_name(f"{path.name}.{os.getpid()}.tmp")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def hold_run_dir(run_dir: str | os.PathLike) -> Path:
    """Claim ``run_dir`` for this process until it exits; returns the lock file.

    Raises:
        FileExistsError: a live process (on this host, or any process on another host) holds ``run_dir``; the
            message names it.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / LOCK
    record = json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "started": time.time()})
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                held = json.loads(path.read_text() or "{}")
            except (OSError, ValueError):
                held = {}
            same_host = held.get("host") == socket.gethostname()
            if same_host and held.get("pid") == os.getpid():  # this process again (jobs of one sweep process)
                return path
            if held and (not same_host or _alive(int(held.get("pid", -1)))):
                where = "" if same_host else f" on host {held.get('host')!r}"
                raise FileExistsError(
                    f"run_dir={str(run_dir)!r} is in use by process {held.get('pid')}{where} ({path}): two runs in "
                    "one run_dir would mix their logs, buffer and checkpoint; give this run another run_dir"
                    + ("" if same_host else f", or delete {path} if that process is gone")
                ) from None
            path.unlink(missing_ok=True)  # its process is gone: a stale lock
            continue
        with os.fdopen(fd, "w") as f:
            f.write(record)
        atexit.register(_release, path, os.getpid())
        return path
    raise FileExistsError(f"run_dir={str(run_dir)!r}: could not take {path} (another process keeps taking it)")


def _release(path: Path, pid: int) -> None:
    with contextlib.suppress(OSError, ValueError):
        if json.loads(path.read_text()).get("pid") == pid:
            path.unlink()


def _is_run_output(name: str) -> bool:
    """One of the recipe's own outputs, or a temporary file of a save that a kill interrupted."""
    saving = name.endswith(".tmp") and name.startswith(("checkpoint.pt.", "buffer-", "evaluated.json."))
    return name in RUN_OUTPUTS or saving


def restart_unsaved_run(run_dir: str | os.PathLike) -> list[str]:
    """Remove what a run stopped before its first checkpoint left in ``run_dir``; returns the names removed.

    Only a ``run_dir`` with no ``checkpoint.pt`` and nothing but the recipe's own outputs (:data:`RUN_OUTPUTS`,
    and the temporary files of a first save that a kill interrupted) is cleared: a folder holding anything else is left alone (the caller refuses it).
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir() or (run_dir / "checkpoint.pt").exists():
        return []
    held = [p for p in run_dir.iterdir() if p.name != LOCK]
    if not any(p.name == "config.yaml" for p in held) or not all(_is_run_output(p.name) for p in held):
        return []
    removed = []
    for p in held:
        if p.name in ("hydra", ".hydra"):  # this start's own hydra log is already there
            continue
        shutil.rmtree(p) if p.is_dir() else p.unlink()
        removed.append(p.name)
    return sorted(removed)


class Preemption:
    """A flag set by SIGTERM, SIGUSR1, SIGUSR2 or SIGINT, read by the training loop at its next safe point.

    Use as a context manager around the loop (the previous handlers come back at exit). A second signal while
    the checkpoint is being saved does not interrupt the save; a third one raises ``KeyboardInterrupt``.

    Examples:
        >>> import signal
        >>> with Preemption() as stop:
        ...     signal.raise_signal(signal.SIGUSR1)
        ...     stop.wait(timeout=5)
        'SIGUSR1'
    """

    SIGNALS = ("SIGTERM", "SIGUSR1", "SIGUSR2", "SIGINT")

    def __init__(self) -> None:
        self.requested: str | None = None
        self._count = 0
        self._previous: dict[int, object] = {}
        self._first: tuple[int, object] | None = None  # the first signal and the handler it had before

    def _handle(self, signum: int, frame) -> None:
        self._count += 1
        if self.requested is None:
            self.requested = signal.Signals(signum).name
            self._first = (signum, self._previous.get(signum))
        if self._count >= 3:
            raise KeyboardInterrupt(f"{self.requested} received three times: stopping without a checkpoint")

    def __enter__(self) -> Preemption:  # noqa: PYI034 - typing.Self needs Python 3.11
        for name in self.SIGNALS:
            sig = getattr(signal, name, None)
            if sig is not None:
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def wait(self, timeout: float) -> str | None:
        """Wait up to ``timeout`` seconds for a signal to be handled (Python runs handlers between bytecodes of the
        main thread, so a signal just sent may not have been seen yet); returns :attr:`requested`."""
        end = time.monotonic() + timeout
        while self.requested is None and time.monotonic() < end:
            time.sleep(0.01)
        return self.requested

    def hand_on(self) -> None:
        """For a requeue signal (SIGUSR1, SIGUSR2), call the handler it had before (a job scheduler's: submitit
        requeues the job on its preemption signal, then exits), once the checkpoint is saved. SIGTERM and SIGINT are
        never handed on: their previous handlers end the process (Python's raises ``KeyboardInterrupt``; torchrl's
        memmap cleanup re-raises the signal), which would turn the saved, resumable stop into a crash. A returning
        handler leaves the caller to exit."""
        if self._first is None:
            return
        signum, handler = self._first
        requeue = {getattr(signal, name) for name in ("SIGUSR1", "SIGUSR2") if hasattr(signal, name)}
        if signum in requeue and callable(handler):
            handler(signum, None)
