"""Step + render time of the robot tasks, per agent step, against a DMC task measured in the same run.

Each env (made by ``make_env``, frame stack 3, as the recipe trains) takes ``--steps`` random-action agent steps
after a warm-up; envs are timed in ``--rounds`` interleaved rounds and the median is kept (other processes share
these CPUs). One robot agent step is 20 MuJoCo substeps and one 84x84 render; the baseline's is its DMC-GB action
repeat of physics steps and one render. The physics alone (no render) is timed too. Writes a markdown table with
the command at the top.

Usage:
    python -m bench.robot_speed --steps 40 --rounds 3 --out results/bench
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

from bench._timing import add_output, bench_command, output_stem, write_results
from torchrl_pqda.envs import make_env
from torchrl_pqda.envs.robot import load


def time_env(env, steps: int) -> float:
    """Mean ms per agent step of ``env.rand_step`` over ``steps`` steps (after a 3-step warm-up)."""
    td = env.reset()
    for _ in range(3):
        td = env.rand_step(td)["next"]
    start = time.perf_counter()
    for _ in range(steps):
        td = env.rand_step(td)["next"]
        if td["done"].item():
            td = env.reset()
    return (time.perf_counter() - start) / steps * 1e3


def time_physics(task: str, steps: int) -> float:
    """ms per agent step of the dm_control robot env alone (20 substeps, no render)."""
    env = load(task.split("-", 1)[1], seed=0)
    env.reset()
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for _ in range(steps):
        if env.step(rng.uniform(-1, 1, 3)).last():
            env.reset()
    return (time.perf_counter() - start) / steps * 1e3


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default="robot-reach,robot-peg_in_box")
    p.add_argument("--baseline", default="cartpole-swingup", help="DMC task timed in the same run")
    p.add_argument("--qualities", default="standard,fast")
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--rounds", type=int, default=3)
    add_output(p, "results/bench", "robot_speed")
    args = p.parse_args()

    tasks = [args.baseline, *args.tasks.split(",")]
    qualities = args.qualities.split(",")
    envs = {(t, q): make_env(t, seed=0, render_quality=q) for t in tasks for q in qualities}
    times: dict = {k: [] for k in envs}
    physics: dict = {t: [] for t in tasks[1:]}
    for _ in range(args.rounds):
        for key, env in envs.items():
            times[key].append(time_env(env, args.steps))
        for t, samples in physics.items():
            samples.append(time_physics(t, args.steps))
    med = {k: statistics.median(v) for k, v in times.items()}

    lines = [
        "# Robot tasks: step + render time per agent step",
        "",
        f"`{bench_command()}`",
        "",
        (f"{platform.processor() or platform.machine()}, MUJOCO_GL software rendering, 84x84, frame stack 3; "
         f"median of {args.rounds} interleaved rounds of {args.steps} random-action steps; CPUs shared with "
         "other jobs, so compare ratios within this table."),
        "",
        "| task | quality | ms / agent step | vs " + args.baseline + " (same quality) | physics only, ms |",
        "|---|---|---|---|---|",
    ]
    for t in tasks:
        for q in qualities:
            ratio = med[(t, q)] / med[(args.baseline, q)]
            phys = f"{statistics.median(physics[t]):.2f}" if t in physics else "-"
            lines.append(f"| {t} | {q} | {med[(t, q)]:.1f} | {ratio:.2f} | {phys} |")
    ms = {f"{t}/{q}": round(v, 2) for (t, q), v in med.items()}
    write_results(output_stem(args), {"command": bench_command(), "ms_per_agent_step": ms}, lines)


if __name__ == "__main__":
    main()
