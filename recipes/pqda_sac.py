"""Train PQDA (or a baseline preset) from pixels on DMControl: ``python recipes/pqda_sac.py [algo=sac] ...``.

Config: the schema ``torchrl_pqda/runner/config.py`` (every field, its type, default and rule) composed with
``configs/`` (its registries and the task, algo and budget groups), checked in full before anything runs. The loop,
top to bottom: collect one step (random actions for the seed frames) -> store it (pixels, masks) -> ``utd``
updates on sampled, augmented batches (plus ``collect.burst_updates`` at once when the seed frames are in;
each update checked for divergence) -> periodic checkpoint -> periodic deterministic evaluation (after the
checkpoint of the same frame, so a failing evaluation loses nothing).

A sweep runs it once per job through hydra's launchers: ``python recipes/pqda_sac.py -m seed=0,1,2 algo=sac,pqda``
(one after the other), ``hydra/launcher=joblib`` (in parallel here), ``hydra/launcher=slurm`` (SLURM jobs).
"""

from __future__ import annotations

import functools
import logging
import math
import sys
import time
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from torchrl_pqda.data.replay import select_stored
from torchrl_pqda.evaluation import evaluate, mode_env_factory, summarise
from torchrl_pqda.evaluation.mask_quality import MaskMonitor
from torchrl_pqda.evaluation.probe import make_probe
from torchrl_pqda.evaluation.sources import EvalSources, check_disjoint, training_frames
from torchrl_pqda.keys import TRAJ_ID
from torchrl_pqda.runner.checkpoint import load_run, record_evaluation, save_run
from torchrl_pqda.runner.config import register_configs
from torchrl_pqda.runner.config_checks import check_run_dir, preflight, validate_config
from torchrl_pqda.runner.counters import RunCounters
from torchrl_pqda.runner.divergence import FiniteActions, check_policy, check_update
from torchrl_pqda.runner.factories import (
    make_agent,
    make_buffer,
    make_collector,
    make_prefetcher,
    make_train_env,
    resolve_device,
)
from torchrl_pqda.runner.reporting import log_video_file, make_logger, metrics_mean, record_video
from torchrl_pqda.runner.run_dir import PREEMPTED_EXIT, Preemption, hold_run_dir, restart_unsaved_run
from torchrl_pqda.runner.run_logs import read_scalars, truncate_csv_logs
from torchrl_pqda.runner.sweep import claim_run_dir, current_job, threads_per_job


def evaluate_agent(cfg, agent, make_eval_env, logger, frames: int, run_dir: Path, probe=None) -> float:
    """Deterministic returns on the train look and the configured test modes, logged per mode; the invariance
    probe's ratios and action gaps."""
    agent.policy.eval()
    seed = cfg.seed + cfg.eval.seed_offset
    records = evaluate(agent.policy, make_eval_env, ["train", *cfg.eval.looks], cfg.eval.episodes, seed)
    if cfg.eval.save_video:
        video = run_dir / f"eval_train_{frames}.mp4"
        record_video(make_eval_env("train", seed), agent.policy, video)
        log_video_file(logger, "eval/video_train", video, frames)  # wandb: the run's media too
    for name, value in (probe(agent.policy) if probe else {}).items():
        logger.log_scalar(f"probe/{name}", value, step=frames)
    agent.policy.train()
    means = {row["mode"]: row["mean"] for row in summarise(records)}
    for mode, value in means.items():
        logger.log_scalar(f"eval/return_{mode}", value, step=frames)
    return means["train"]


register_configs()  # the schema the configs start from, before hydra composes them


@hydra.main(config_path="../configs", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    validate_config(cfg)  # every field, before anything is built
    hold_run_dir(cfg.run_dir)  # one process per run_dir, claimed before anything is written
    if cfg.resume == "auto":  # a requeued job continues its checkpoint; a first start starts
        cfg.resume = (Path(cfg.run_dir) / "checkpoint.pt").is_file()
    restarted = restart_unsaved_run(cfg.run_dir)  # a run stopped before its first checkpoint starts again
    if restarted:
        print(f"run_dir {cfg.run_dir} held a run stopped before its first checkpoint: starting it again from "
              f"frame 0 (replaced {', '.join(restarted)})")
        cfg.resume = False
    check_run_dir(cfg.run_dir, cfg.resume)  # a new run never appends to another's logs
    job = current_job()  # None unless a hydra launcher runs this as a job of a sweep (-m)
    if job:
        claim_run_dir(cfg.run_dir, job)  # two parallel jobs of a sweep never share a run_dir
    torch.manual_seed(cfg.seed)
    threads = threads_per_job(cfg.threads, job["n_jobs"] if job else 1)  # parallel jobs x threads = cores
    if threads:
        torch.set_num_threads(threads)
    device = resolve_device(cfg.device)
    run_dir = Path(cfg.run_dir)
    plain_cfg = OmegaConf.to_container(cfg, resolve=True)
    run_dir.mkdir(parents=True, exist_ok=True)
    OmegaConf.save({**plain_cfg, "threads": threads}, run_dir / "config.yaml")  # for aggregation: preset, task, seed
    sources = EvalSources.from_paths(cfg.eval.dmcgb_root, video_easy_dir=cfg.eval.video_easy_dir,
                                     video_hard_dir=cfg.eval.video_hard_dir, color_dir=cfg.eval.color_dir,
                                     distracting_cs_dir=cfg.eval.distracting_cs_dir)
    check_disjoint(training_frames(plain_cfg), sources, cfg.eval.looks)  # before anything trains
    env = make_train_env(cfg)
    make_eval_env = mode_env_factory(plain_cfg["env"], sources=sources)  # (mode, seed) -> env
    agent = make_agent(cfg, env, device)
    dtype = agent.encoder.module.compute_dtype(device)
    print(f"precision={cfg.precision}: the encoder computes in {dtype} on {device}")
    buffer = make_buffer(cfg)
    ckpt_bytes = 3 * sum(t.numel() * t.element_size() for t in agent.state_dict().values())  # weights + Adam's
    preflight(cfg, env, buffer, make_eval_env, ckpt_bytes)  # eval envs, augmentations, disk: before the first step
    for t in buffer.transform:  # which background each augmentation draws from: a streamed folder or a pool
        if getattr(t, "background", None) is not None:
            print(f"{type(t).__name__}: background {t.background!r}")
    batches = make_prefetcher(cfg, buffer)  # same seed, same batches, prefetched or not
    counters = RunCounters()
    if cfg.resume:
        counters = load_run(run_dir, agent, buffer, cfg=plain_cfg, prefetcher=batches)
        truncate_csv_logs(run_dir, counters.frames, counters.evaluated)  # what a killed run logged after
        logged = read_scalars(run_dir, "eval").get("return_train")  # the checkpoint precedes its frame's eval
        counters.last_eval = logged[-1][1] if logged else counters.last_eval
    logger = make_logger(cfg.logger.backend, run_dir, cfg.logger.project, plain_cfg,
                         group=f"{cfg.preset}-{cfg.env.task}")
    repeat, total = cfg.env.action_repeat, cfg.collect.frames
    report_env = functools.partial(make_train_env, cfg, seed=cfg.seed + cfg.eval.seed_offset)
    probe = make_probe(plain_cfg, sources, make_eval_env)  # eval.probe_steps; None when 0
    masks = MaskMonitor(report_env if cfg.mask.kind != "none" else None, cfg.mask.report_every, cfg.mask.report_steps)

    def evaluate_if_due() -> None:  # a period boundary passed since the last evaluation, or the budget's end
        if counters.eval_due(cfg.eval.every_frames, total):
            frames = counters.frames
            counters.last_eval = evaluate_agent(cfg, agent, make_eval_env, logger, frames, run_dir, probe)
            counters.evaluated = frames
            record_evaluation(run_dir, frames)
            masks.evaluated(logger, agent.policy, frames)  # mask/fraction_collected, a mask report every N

    evaluate_if_due()  # an evaluation a killed run had not finished
    steps_left = max(total - counters.frames, 0) // repeat
    # a NaN action stops the run; the update count it reports is shared with collector worker processes
    policy = FiniteActions(agent.policy, functools.partial(int, agent.num_updates.share_memory_()))
    collector = make_collector(  # collect.workers processes (1: this one); frames here are agent steps
        cfg, policy, env=env, device=device, total_frames=steps_left,
        init_random_frames=max(cfg.collect.seed_frames - counters.frames, 0) // repeat,
    ) if steps_left else []
    first_traj = counters.trajectories  # a resumed run's collector numbers its trajectories from 0
    bar = tqdm(total=total, initial=counters.frames, unit="frame", desc=cfg.preset)
    history, t0, start_frames, updates_due = [], time.time(), counters.frames, 0.0
    next_ckpt = (counters.frames // cfg.checkpoint.every_frames + 1) * cfg.checkpoint.every_frames
    checkpoint = functools.partial(save_run, run_dir, agent, plain_cfg, counters,
                                   buffer if cfg.checkpoint.save_buffer else None, prefetcher=batches)
    # SIGTERM, SIGUSR1/2, SIGINT: checkpoint at the next step, then exit; torchrl's log lines print above the bar
    with Preemption() as stop, logging_redirect_tqdm(loggers=[logging.getLogger("torchrl")]):
        for batch in collector:
            batch[TRAJ_ID] += first_traj
            counters.trajectories = int(batch[TRAJ_ID].max()) + 1
            batches.extend(select_stored(batch).cpu())
            masks.collected(batch)
            counters.frames += batch.numel() * repeat
            for ep_return in batch["next", "episode_reward"][batch["next", "done"]].tolist():
                logger.log_scalar("train/episode_return", ep_return, step=counters.frames)
            if counters.frames >= cfg.collect.seed_frames:
                if counters.updates == 0:  # the seed phase is over: DMC-GB runs a burst of updates at once
                    updates_due += cfg.collect.burst_updates
                updates_due += cfg.collect.utd * batch.numel()
                while updates_due >= 1:
                    history.append(agent.update(batches.sample().to(device)))
                    counters.updates += 1
                    check_update(history[-1], counters.updates, cfg.checks.max_abs_loss)  # NaN, diverged: stop
                    updates_due -= 1
                    if counters.updates % cfg.logger.log_every == 0:
                        for k, v in metrics_mean(history).items():
                            logger.log_scalar(f"train/{k}", v, step=counters.frames)
                        history = []
            collector.update_policy_weights_()
            if counters.frames >= next_ckpt or counters.frames >= total:
                check_policy(policy, batch["next"])  # no checkpoint of weights whose actions overflow
                checkpoint()
                next_ckpt += cfg.checkpoint.every_frames
            evaluate_if_due()
            bar.update(batch.numel() * repeat)
            last = counters.last_eval
            bar.set_postfix(fps=f"{(counters.frames - start_frames) / (time.time() - t0):.0f}",
                            eval="-" if math.isnan(last) else f"{last:.1f}", updates=counters.updates)
            if stop.requested:  # a safe point: the step is stored, its updates done
                checkpoint()
                break
    bar.close()
    batches.close()
    if steps_left:
        collector.shutdown()
    logger.close()  # finishes a wandb run: the next job of a sweep may start in this process
    if stop.requested:
        print(f"{stop.requested}: stopped at {counters.frames} frames with a checkpoint in {run_dir}; "
              f"resume=true continues it (exit {PREEMPTED_EXIT})")
        stop.hand_on()  # a job scheduler's own handler (submitit's requeue), now that the checkpoint is saved
        sys.exit(PREEMPTED_EXIT)
    print(f"done: {counters.frames} frames, {counters.updates} updates, "
          f"last eval return {counters.last_eval:.1f}; run dir {run_dir}")


if __name__ == "__main__":
    main()
