"""What one evaluation episode costs per mode, and what an evaluation plan (runs x modes x episodes) costs.

One policy (an exported policy or a checkpoint: what ``recipes/eval_cvdmc.py`` runs), one env per mode built as
``eval_cvdmc`` builds it (the policy's training config, DMC-GB's data root), full episodes with the
deterministic policy, the modes in turn each round (round robin, so that load drift hits every mode alike).
Per mode: the median wall and CPU (this process, its threads included) seconds per episode, and the env's
construction. The estimate multiplies the CPU figures out for ``--plan-runs`` x the modes x ``--plan-episodes``
(plus one policy load and one env build per run and mode) and divides by ``--plan-jobs`` parallel processes: a
floor that holds when nothing else shares the cores. Writes ``<out>.md`` and ``<out>.json`` with the load average.

    python -m bench.eval_cost --ckpt results/policies/cartpole-swingup/pqda-s0.pt --threads 1 --rounds 3
    # before the study's policies exist, a smoke export of the same shape (budget=cpu), e.g.:
    FRAMES=2000 CKPT_EVERY=1000 PRESETS=sac SEEDS=3 OUT=runs/smoke-study recipes/study.sh
    python recipes/export_policy.py runs/smoke-study/sac-s3 --out runs/smoke-study-policies
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from bench._timing import add_output, bench_command, output_stem, write_results
from torchrl_pqda.data.dmcgb import find_root
from torchrl_pqda.envs.looks import CVDMC_MODES, DMCGB_MODES, modes_from_arg
from torchrl_pqda.evaluation import TEST_SEED_OFFSET, mode_env_factory
from torchrl_pqda.evaluation.sources import EvalSources
from torchrl_pqda.runner.checkpoint import load_policy


def _timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ckpt", required=True, help="an exported policy or a checkpoint")
    p.add_argument("--looks", default=",".join(("train", *DMCGB_MODES, *CVDMC_MODES)))
    p.add_argument("--rounds", type=int, default=3, help="episodes per mode")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--dmcgb-root", default=None, help="default: found as the tests find it ($PQDA_DMCGB_ROOT, ...)")
    p.add_argument("--plan-runs", type=int, default=9)
    p.add_argument("--plan-episodes", type=int, default=30)
    p.add_argument("--plan-jobs", type=int, default=2)
    add_output(p, "results/bench", "eval_cost")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    root = args.dmcgb_root or find_root()
    (policy, cfg), load_wall, load_cpu = _timed(lambda: load_policy(args.ckpt))
    make = mode_env_factory(cfg["env"], sources=EvalSources.from_paths(root))
    modes = modes_from_arg(args.looks)
    seed = cfg["seed"] + TEST_SEED_OFFSET
    envs, build = {}, {}
    for mode in modes:
        envs[mode], *build[mode] = _timed(lambda m=mode: make(m, seed))
    wall = {m: [] for m in modes}
    cpu = {m: [] for m in modes}
    steps = {}
    try:
        for _ in range(args.rounds):
            for mode in modes:
                with set_exploration_type(ExplorationType.DETERMINISTIC):
                    td, w, c = _timed(lambda m=mode: envs[m].rollout(100_000, policy, break_when_any_done=True))
                wall[mode].append(w)
                cpu[mode].append(c)
                steps[mode] = td.shape[-1]
    finally:
        for env in envs.values():
            env.close()
    load = os.getloadavg()
    per_mode = {m: {"wall_s": statistics.median(wall[m]), "cpu_s": statistics.median(cpu[m]), "steps": steps[m],
                    "build_wall_s": build[m][0], "build_cpu_s": build[m][1]} for m in modes}
    cpu_total = args.plan_runs * (load_cpu + sum(args.plan_episodes * r["cpu_s"] + r["build_cpu_s"]
                                                 for r in per_mode.values()))
    episodes = args.plan_runs * len(modes) * args.plan_episodes
    estimate = {"runs": args.plan_runs, "modes": len(modes), "episodes_per_mode": args.plan_episodes,
                "episodes": episodes, "cpu_hours": cpu_total / 3600, "jobs": args.plan_jobs,
                "wall_hours_floor": cpu_total / 3600 / args.plan_jobs,
                "wall_hours_at_this_load": args.plan_runs * sum(args.plan_episodes * r["wall_s"] + r["build_wall_s"]
                                                                for r in per_mode.values()) / 3600 / args.plan_jobs}
    command = bench_command()
    lines = [f"`{command}`", "",
             (f"Policy {args.ckpt} ({cfg['env']['task']}, {cfg['env']['image_size']} px, render "
             f"{cfg['env'].get('render_quality')}, action repeat {cfg['env'].get('action_repeat')}); DMC-GB data "
             f"{root}; torch threads {args.threads}; median of {args.rounds} episodes per mode, modes in turn. "
             f"Load average at the end {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} (1/5/15 min) on "
             f"{os.cpu_count()} cores, shared: wall times are noise, CPU times less so."), "",
             "| mode | steps | wall s / episode | CPU s / episode | env build wall s | ratio to train (CPU) |",
             "|---|---|---|---|---|---|"]
    base = per_mode.get("train", next(iter(per_mode.values())))["cpu_s"]
    lines += [f"| {m} | {r['steps']} | {r['wall_s']:.2f} | {r['cpu_s']:.2f} | {r['build_wall_s']:.2f} | "
              f"{r['cpu_s'] / base:.2f} |" for m, r in per_mode.items()]
    lines += ["", f"Policy load: {load_wall:.1f} s wall, {load_cpu:.1f} s CPU.", "",
              (f"Estimate: {args.plan_runs} runs x {len(modes)} modes x {args.plan_episodes} episodes = {episodes} "
              f"episodes, {estimate['cpu_hours']:.2f} CPU-hours; with {args.plan_jobs} processes on otherwise idle "
              f"cores at least {estimate['wall_hours_floor']:.2f} h wall; at this run's wall times (the load above) "
               f"{estimate['wall_hours_at_this_load']:.2f} h.")]
    write_results(output_stem(args), {"command": command, "policy": args.ckpt, "loadavg": load, "threads": args.threads,
                             "load_wall_s": load_wall, "load_cpu_s": load_cpu, "per_mode": per_mode,
                             "estimate": estimate}, lines)


if __name__ == "__main__":
    main()
