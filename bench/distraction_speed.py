"""Step + render time of every benchmark mode against ``train``, measured in the same run, as ratios.

Each mode's env takes ``--steps`` zero-action agent steps (one render each) after a warm-up; modes are timed in
``--rounds`` interleaved rounds and the median per-step time is kept (other processes share these CPUs).
Episode reset time (recolouring + texture upload, clip choice) is measured separately. Writes a markdown table
and a JSON file, with the command at the top.

Usage:
    python -m bench.distraction_speed --task walker-walk --steps 60 --rounds 3 \\
        --dmcgb-root ../shared/data/dmcgb --out results/bench
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import torch

from bench._timing import add_output, bench_command, output_stem, write_results
from torchrl_pqda.envs import make_env
from torchrl_pqda.envs.looks import modes_from_arg
from torchrl_pqda.evaluation.sources import EvalSources


def time_steps(env, steps: int) -> float:
    """Seconds per agent step (step + render + distraction) over ``steps`` zero-action steps."""
    td = env.reset()
    action = torch.zeros(env.action_spec.shape)
    for _ in range(3):  # warm-up (first renders, clip decode)
        td["action"] = action
        td = env.step(td)["next"]
    t0 = time.perf_counter()
    for _ in range(steps):
        td["action"] = action
        td = env.step(td)["next"]
    return (time.perf_counter() - t0) / steps


def time_resets(env, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        env.reset()
    return (time.perf_counter() - t0) / n


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="walker-walk")
    p.add_argument("--looks", default="all")
    p.add_argument("--steps", type=int, default=60)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--resets", type=int, default=3)
    p.add_argument("--render-quality", default="standard", choices=["standard", "fast"])
    p.add_argument("--dmcgb-root", default=None, help="DMC-GB data root (video_easy/, video_hard/, colours)")
    add_output(p, "results/bench", "distraction_speed")
    args = p.parse_args()
    command = bench_command()

    modes = modes_from_arg(args.looks)
    if "train" not in modes:
        modes = ["train", *modes]
    sources = EvalSources.from_paths(args.dmcgb_root)
    envs = {m: make_env(args.task, seed=0, look=sources.look(m),
                        render_quality=args.render_quality)
            for m in modes}
    step_times: dict[str, list[float]] = {m: [] for m in modes}
    for r in range(args.rounds):
        for m in modes:
            step_times[m].append(time_steps(envs[m], args.steps))
        print(f"round {r + 1}/{args.rounds} done", flush=True)
    reset_times = {m: time_resets(envs[m], args.resets) for m in modes}
    step = {m: statistics.median(v) for m, v in step_times.items()}
    rows = [
        {"mode": m, "step_ms": 1e3 * step[m], "ratio": step[m] / step["train"], "reset_ms": 1e3 * reset_times[m],
         "reset_ratio": reset_times[m] / reset_times["train"]}
        for m in modes
    ]
    result = {
        "command": command, "task": args.task, "render_quality": args.render_quality, "steps": args.steps,
        "rounds": args.rounds, "dmcgb_root": args.dmcgb_root, "machine": platform.platform(),
        "torch_threads": torch.get_num_threads(), "rows": rows,
    }
    lines = [
        f"`{command}`",
        "",
        (f"Task {args.task}, {args.render_quality} rendering, 84x84, median over {args.rounds} interleaved rounds of "
        f"{args.steps} agent steps (step + render + distraction); reset = mean of {args.resets} episode resets."),
        "",
        "| mode | step ms | step / train | reset ms | reset / train |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| {r['mode']} | {r['step_ms']:.2f} | {r['ratio']:.3f} | {r['reset_ms']:.1f} | {r['reset_ratio']:.2f} |"
              for r in rows]
    write_results(output_stem(args), result, lines)


if __name__ == "__main__":
    main()
