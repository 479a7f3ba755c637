"""What a run needs when one of hydra's launchers starts it as a job of a sweep (``recipe -m ...``).

Hydra runs each job of ``python recipes/pqda_sac.py -m seed=0,1,2 algo=sac,pqda`` with its own config; the
launcher decides where: one after the other in this process (hydra's basic launcher), in parallel worker
processes (``hydra/launcher=joblib``, which reuses its processes between jobs), or as SLURM jobs
(``hydra/launcher=slurm``, submitit). Whatever the launcher, a job here

- gets a share of the machine's cores when ``threads`` is not set (:func:`threads_per_job`): ``n_jobs`` parallel
  jobs x threads = cores;
- owns its ``run_dir``: :func:`claim_run_dir` refuses a second job of the same sweep in it (two jobs writing one
  checkpoint and one set of logs would each silently corrupt the other).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["SweepJob", "claim_run_dir", "current_job", "threads_per_job"]

_CLAIM_FILE = "sweep_job.json"


class SweepJob(dict):
    """A job of a sweep: ``sweep_dir``, ``num`` (its index), ``overrides`` and ``n_jobs`` (parallel jobs, or 1)."""


def current_job() -> SweepJob | None:
    """The sweep job this process runs (from hydra's runtime config), or ``None`` outside a hydra multirun."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    if not HydraConfig.initialized():
        return None
    hydra_cfg = HydraConfig.get()
    if hydra_cfg.mode != RunMode.MULTIRUN:
        return None
    target = str(hydra_cfg.launcher.get("_target_", ""))
    n_jobs = int(hydra_cfg.launcher.get("n_jobs", 1)) if "joblib" in target.lower() else 1
    return SweepJob(sweep_dir=str(Path(hydra_cfg.sweep.dir).resolve()), num=int(hydra_cfg.job.num),
                    overrides=list(hydra_cfg.overrides.task), n_jobs=n_jobs)


def threads_per_job(threads: int | None, n_jobs: int, cores: int | None = None) -> int | None:
    """Torch threads of one job: ``threads`` when set, else the cores shared by the ``n_jobs`` parallel jobs.

    ``n_jobs`` of joblib may be ``-1`` (one job per core) or another negative count (cores + 1 + n_jobs).
    ``None`` (torch's default) for a job that runs alone.

    Examples:
        >>> threads_per_job(None, n_jobs=4, cores=16), threads_per_job(2, n_jobs=4, cores=16)
        (4, 2)
        >>> threads_per_job(None, n_jobs=-1, cores=16), threads_per_job(None, n_jobs=1, cores=16)
        (1, None)
    """
    if threads:
        return int(threads)
    cores = cores or os.cpu_count() or 1
    jobs = n_jobs if n_jobs > 0 else max(1, cores + 1 + n_jobs)
    return None if jobs == 1 else max(1, cores // jobs)


def claim_run_dir(run_dir: str | os.PathLike, job: SweepJob) -> None:
    """Mark ``run_dir`` as job ``job["num"]``'s of its sweep; refuse it when another job of the sweep has it.

    The mark (``run_dir/sweep_job.json``) is created atomically, so two parallel jobs cannot both take a dir.
    The same job starting again (a SLURM requeue, a relaunched sweep) or a job of another sweep may reuse it.

    Raises:
        FileExistsError: another job of the same sweep holds ``run_dir``; the message names both jobs'
            overrides and how to give each its own ``run_dir``.
    """
    path = Path(run_dir) / _CLAIM_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    record = json.dumps(dict(job))
    tmp = path.with_name(f"{_CLAIM_FILE}.{os.getpid()}.tmp")
    tmp.write_text(record)
    try:
        os.link(tmp, path)  # atomic, and the file appears with its content: a racing job reads a whole record
        return
    except FileExistsError:
        held = json.loads(path.read_text())
    finally:
        tmp.unlink()
    if held.get("sweep_dir") == job["sweep_dir"] and held.get("num") != job["num"]:
        raise FileExistsError(
            f"run_dir {str(run_dir)!r} is already job {held.get('num')}'s of this sweep ({held.get('overrides')}); "
            f"job {job['num']} ({job['overrides']}) would overwrite its logs and checkpoint. The default run_dir "
            "names the preset, task and seed only: when sweeping another field, put it in run_dir, e.g. "
            "run_dir='runs/lmbda${agent.lmbda}-${preset}-${env.task}-s${seed}'."
        )
    path.write_text(record)
