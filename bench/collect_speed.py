"""Collection speed with ``collect.workers`` = 1 and 2, measured in the same run, as frames/s and ratios.

Each variant is the recipe's collector (``make_collector``: a TorchRL ``Collector`` in this process, or a
``MultiSyncCollector`` whose workers build their own training env, mask transform included) over the preset's
training env, stepping the agent's own policy (each worker runs a copy). All collectors are built first (their
startup: spawning the workers, building their envs, is timed on its own), then timed in ``--rounds`` interleaved
rounds of ``--steps`` agent steps each after one warm-up batch; the median per variant is kept. Frames are
environment frames (agent steps x action repeat), DMControl-GB's unit. Beside the wall-clock rate, the CPU time
the variant's processes (this one and its workers) spent per frame: the work it costs, which the other processes
on a shared machine disturb less than the rate. Other processes share these CPUs: read the ratios, not the
absolute figures; the load average is written at the start, after each round and at the end.

Usage:
    python -m bench.collect_speed --threads 1 --steps 64 --rounds 3 --out results/bench
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

from bench._timing import add_output, bench_command, output_stem, write_results
from torchrl_pqda.runner.factories import make_agent, make_collector, make_train_env

ROOT = Path(__file__).resolve().parents[1]
_TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def cpu_seconds(collector) -> float:
    """CPU seconds (user + system) used so far by this process and the collector's worker processes (Linux)."""
    total = time.process_time()
    for proc in getattr(collector, "procs", []):
        fields = Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        total += (int(fields[11]) + int(fields[12])) / _TICK  # utime, stime (man 5 proc, fields 14 and 15)
    return total


def loadavg() -> float | None:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else None


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--algo", default="pqda", help="preset (pqda: GMM masks computed in the collecting process)")
    p.add_argument("--task", default="cartpole-swingup")
    p.add_argument("--render-quality", default="standard", choices=["standard", "fast"])
    p.add_argument("--workers", default="1,2", help="comma-separated collect.workers variants")
    p.add_argument("--frames-per-batch", type=int, default=1, help="agent steps per batch and worker (recipe: 1)")
    p.add_argument("--steps", type=int, default=64, help="agent steps timed per round and variant")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--threads", type=int, default=1, help="torch threads of this process (each worker: 1)")
    add_output(p, "results/bench", "collect_speed")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    loads = {"start": loadavg(), "rounds": []}
    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        cfg = compose("config", overrides=[f"algo={args.algo}", f"task={args.task}",
                                           f"env.render_quality={args.render_quality}", "device=cpu",
                                           f"collect.frames_per_batch={args.frames_per_batch}"])
    env = make_train_env(cfg)
    agent = make_agent(cfg, env)
    variants = [int(w) for w in args.workers.split(",")]
    collectors, iterators, startup = {}, {}, {}
    for w in variants:
        cfg.collect.workers = w
        t0 = time.perf_counter()
        collectors[w] = make_collector(cfg, agent.policy, total_frames=-1, env=make_train_env(cfg) if w == 1 else None)
        iterators[w] = iter(collectors[w])
        next(iterators[w])  # warm-up batch: first renders, workers' first policy call
        startup[w] = time.perf_counter() - t0
    env.close()
    times: dict[int, list[float]] = {w: [] for w in variants}
    cpu: dict[int, list[float]] = {w: [] for w in variants}
    for _ in range(args.rounds):
        for w in variants:
            steps, t0, c0 = 0, time.perf_counter(), cpu_seconds(collectors[w])
            while steps < args.steps:
                steps += next(iterators[w]).numel()
            times[w].append((time.perf_counter() - t0) / steps)  # seconds per agent step
            cpu[w].append((cpu_seconds(collectors[w]) - c0) / steps)  # CPU seconds per agent step, all processes
        loads["rounds"].append(loadavg())
    for c in collectors.values():
        c.shutdown()
    repeat = int(cfg.env.action_repeat)
    base = statistics.median(times[variants[0]])
    base_cpu = statistics.median(cpu[variants[0]])
    rows = {w: {"startup_s": startup[w], "s_per_step": statistics.median(times[w]),
                "frames_per_s": repeat / statistics.median(times[w]),
                "speedup": base / statistics.median(times[w]),
                "cpu_ms_per_frame": 1000 * statistics.median(cpu[w]) / repeat,
                "cpu_ratio": statistics.median(cpu[w]) / base_cpu,
                "speedup_per_round": [a / b for a, b in zip(times[variants[0]], times[w], strict=True)]}
            for w in variants}
    command = bench_command()
    loads["end"] = loadavg()
    load_text = ", ".join(f"{x:.1f}" for x in loads["rounds"])
    lines = [
        f"`{command}`", "",
        (f"{args.algo} on {args.task}, {args.render_quality} rendering, {cfg.env.image_size}px, action repeat "
         f"{repeat}, {args.frames_per_batch} agent step(s) per batch and worker, the agent's policy; median of "
         f"{args.rounds} rounds of {args.steps} agent steps. {os.cpu_count()} CPU cores "
         f"({platform.processor() or platform.machine()}), 1-minute load average {loads['start']:.1f} at the start, "
         f"{load_text} after each round, {loads['end']:.1f} at the end (others share the cores: compare within "
         "this table only)."), "",
        ("| collect.workers | env frames/s | x workers=1 | x workers=1 per round | CPU ms per frame (all processes) "
         "| CPU x workers=1 | startup (s) |"), "|---:|---:|---:|---|---:|---:|---:|",
        *(f"| {w} | {r['frames_per_s']:.0f} | {r['speedup']:.2f} | "
          f"{', '.join(f'{x:.2f}' for x in r['speedup_per_round'])} | {r['cpu_ms_per_frame']:.1f} | "
          f"{r['cpu_ratio']:.2f} | {r['startup_s']:.1f} |" for w, r in rows.items()),
    ]
    write_results(output_stem(args), {"command": command, "config": {"algo": args.algo, "task": args.task,
                  "render_quality": args.render_quality, "frames_per_batch": args.frames_per_batch,
                  "steps": args.steps, "rounds": args.rounds, "threads": args.threads},
                  "loadavg_1min": loads, "cpu_count": os.cpu_count(), "workers": rows,
                  "per_round_s_per_step": times, "per_round_cpu_s_per_step": cpu}, lines)


if __name__ == "__main__":
    main()
