"""Train PQDA (or a baseline preset) from pixels on DMControl: ``python recipes/pqda_sac.py [algo=sac] ...``.

Config: ``configs/config.yaml`` (every field documented there). The loop, top to bottom:
collect one step (random actions for the seed frames) -> store it (pixels, masks) -> ``utd`` updates on
sampled, augmented batches -> periodic deterministic evaluation -> periodic checkpoint.
"""

from __future__ import annotations

import time
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector
from tqdm import tqdm

from torchrl_pqda.data.replay import select_stored
from torchrl_pqda.factories import make_agent, make_buffer, make_train_env, resolve_device
from torchrl_pqda.training import load_run, make_logger, metrics_mean, run_episodes, save_run, write_video


def evaluate(cfg, agent, eval_envs: dict, logger, frames: int, run_dir: Path) -> float:
    agent.policy.eval()
    results = {}
    for mode, env in eval_envs.items():
        returns, videos = run_episodes(env, agent.policy, cfg.eval.episodes, record=cfg.eval.save_video)
        results[mode] = sum(returns) / len(returns)
        logger.log_scalar(f"eval/return_{mode}", results[mode], step=frames)
        if videos:
            write_video(videos[0], run_dir / f"eval_{mode}_{frames}.mp4")
    agent.policy.train()
    return results["train"]


@hydra.main(config_path="../configs", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    torch.manual_seed(cfg.seed)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    device = resolve_device(cfg.device)
    run_dir = Path(cfg.run_dir)
    plain_cfg = OmegaConf.to_container(cfg, resolve=True)
    env = make_train_env(cfg)
    eval_seed = cfg.seed + cfg.eval.seed_offset
    eval_envs = {mode: make_train_env(cfg, seed=eval_seed, mode=mode, mask=False)
                 for mode in ["train", *cfg.eval.modes]}
    agent = make_agent(cfg, env, device)
    buffer = make_buffer(cfg, scratch_dir=cfg.buffer.scratch_dir)
    counters = {"frames": 0, "updates": 0, "last_eval": float("nan")}
    if cfg.resume:
        counters = load_run(run_dir, agent, buffer)
    logger = make_logger(cfg.logger.backend, run_dir, cfg.logger.project, plain_cfg)
    repeat = cfg.env.action_repeat
    steps_left = max(cfg.collect.frames - counters["frames"], 0) // repeat
    collector = Collector(
        env, agent.policy, frames_per_batch=cfg.collect.frames_per_batch, total_frames=steps_left,
        init_random_frames=max(cfg.collect.seed_frames - counters["frames"], 0) // repeat, device=device,
        auto_register_policy_transforms=False,  # the policy is stateless: it needs no env-side transform
    )
    bar = tqdm(total=cfg.collect.frames, initial=counters["frames"], unit="frame", desc=cfg.algo.name)
    history, t0, start_frames, updates_due = [], time.time(), counters["frames"], 0.0
    next_eval = (counters["frames"] // cfg.eval.every_frames + 1) * cfg.eval.every_frames
    next_ckpt = (counters["frames"] // cfg.checkpoint.every_frames + 1) * cfg.checkpoint.every_frames
    for batch in collector:
        buffer.extend(select_stored(batch).cpu())
        counters["frames"] += batch.numel() * repeat
        for ep_return in batch["next", "episode_reward"][batch["next", "done"]].tolist():
            logger.log_scalar("train/episode_return", ep_return, step=counters["frames"])
        if counters["frames"] >= cfg.collect.seed_frames:
            updates_due += cfg.collect.utd * batch.numel()
            while updates_due >= 1:
                history.append(agent.update(buffer.sample().to(device)))
                counters["updates"] += 1
                updates_due -= 1
                if counters["updates"] % cfg.logger.log_every == 0:
                    for k, v in metrics_mean(history).items():
                        logger.log_scalar(f"train/{k}", v, step=counters["frames"])
                    history = []
        collector.update_policy_weights_()
        if counters["frames"] >= next_eval or counters["frames"] >= cfg.collect.frames:
            counters["last_eval"] = evaluate(cfg, agent, eval_envs, logger, counters["frames"], run_dir)
            next_eval += cfg.eval.every_frames
        if counters["frames"] >= next_ckpt or counters["frames"] >= cfg.collect.frames:
            save_run(run_dir, agent, plain_cfg, counters, buffer if cfg.checkpoint.save_buffer else None)
            next_ckpt += cfg.checkpoint.every_frames
        bar.update(batch.numel() * repeat)
        bar.set_postfix(fps=f"{(counters['frames'] - start_frames) / (time.time() - t0):.0f}",
                        eval=f"{counters['last_eval']:.1f}", updates=counters["updates"])
    bar.close()
    collector.shutdown()
    print(f"done: {counters['frames']} frames, {counters['updates']} updates, "
          f"last eval return {counters['last_eval']:.1f}; run dir {run_dir}")


if __name__ == "__main__":
    main()
