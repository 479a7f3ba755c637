"""``colour_change`` with other parameters, on the streams ``bench/mask_quality.py`` recorded: worst IoU per task.

Each configuration is a set of ``ColourChangeModel`` keyword arguments (``--configs``, a JSON object of
name -> kwargs; ``{}`` is today's defaults). Every setting, task and seed of ``bench/mask_quality.py`` (its seeds
``1000 * s + task index``) is replayed into a fresh model per configuration and scored as that bench scores it:
IoU pooled over the stream's frames after the first ``--skip``. Reported per task: the worst over all seeds, the
worst over the seeds below ``--held-out`` and over those from it (a configuration chosen on the first seeds is
checked on the rest), the mean, and the worst when the first episode is left out (a cold model: what has not moved
yet is not found). Replays only, no rendering: ``--frames`` must hold the recorded streams (run
``python -m bench.mask_quality --frames DIR --seeds N`` first).

    python -m bench.mask_params --frames runs/mask_frames --seeds 9 --held-out 6 \\
        --configs '{"before": {"min_rate": 0, "rate_power": 1}, "now": {}}'
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bench._timing import add_output, bench_command, output_stem, write_results
from bench.mask_quality import SETTINGS, stream, stream_path, stream_seed
from torchrl_pqda.transforms.mask_models import ColourChangeModel


def score(frames: np.ndarray, gts: np.ndarray, episode: np.ndarray, kwargs: dict, skip: int) -> tuple[float, float]:
    """Pooled IoU of one stream after ``skip`` frames, and the same without its first episode."""
    model = ColourChangeModel(**kwargs)
    sums = np.zeros((2, 2))  # rows: all scored frames, from episode 2; columns: intersection, union
    for k, (frame, gt) in enumerate(zip(frames, gts)):
        mask = model.apply(frame).astype(bool)
        if k < skip:
            continue
        iu = np.array([(mask & gt).sum(), (mask | gt).sum()])
        sums[0] += iu
        if episode[k] > 0:
            sums[1] += iu
    return tuple(float(i / max(u, 1)) for i, u in sums)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=Path, required=True, help="folder of recorded streams (bench/mask_quality.py)")
    ap.add_argument("--configs", default='{"defaults": {}}', help="JSON: name -> ColourChangeModel kwargs")
    ap.add_argument("--settings", default=",".join(SETTINGS), help=f"comma-separated, of {list(SETTINGS)}")
    ap.add_argument("--seeds", type=int, default=9)
    ap.add_argument("--held-out", type=int, default=6, help="seeds from this index on are reported apart")
    ap.add_argument("--episodes", type=int, default=3, help="episodes per seed (DMC settings)")
    ap.add_argument("--steps", type=int, default=100, help="agent steps per episode at most (DMC settings)")
    ap.add_argument("--robot-episodes", type=int, default=6)
    ap.add_argument("--skip", type=int, default=10)
    add_output(ap, "results/masks", "params")
    args = ap.parse_args(argv)
    configs = json.loads(args.configs)
    if not isinstance(configs, dict) or not all(isinstance(v, dict) for v in configs.values()):
        raise SystemExit(f"--configs must be a JSON object of name -> kwargs, got {args.configs!r}")
    if not 0 < args.held_out < args.seeds:
        raise SystemExit(f"--held-out must be in (0, --seeds={args.seeds}), got {args.held_out}")
    for kwargs in configs.values():
        ColourChangeModel(**kwargs)  # bad kwargs fail here, before any replay
    results: dict = {name: {} for name in configs}
    for setting in args.settings.split(","):
        if setting not in SETTINGS:
            raise SystemExit(f"unknown setting {setting!r}; known: {list(SETTINGS)}")
        tasks, action_repeat, _ = SETTINGS[setting]
        episodes, steps = (args.robot_episodes, 50) if setting == "robot" else (args.episodes, args.steps)
        for i, task in enumerate(tasks):
            ious = {name: [] for name in configs}
            for s in range(args.seeds):
                seed = stream_seed(s, i)
                if not stream_path(args.frames, setting, task, seed, episodes, steps).exists():
                    raise SystemExit(f"{setting} {task} seed {seed} is not recorded in {args.frames}: run "
                                     f"python -m bench.mask_quality --frames {args.frames} --seeds {args.seeds} first")
                frames, gts, episode, _ = stream(args.frames, setting, task, seed, episodes, steps, action_repeat)
                frames = np.ascontiguousarray(frames.permute(0, 2, 3, 1).numpy())
                gts, episode = gts.numpy().astype(bool), episode.numpy()
                for name, kwargs in configs.items():
                    ious[name].append(score(frames, gts, episode, kwargs, args.skip))
            for name in configs:
                every, later = np.array(ious[name]).T
                results[name][f"{setting} {task}"] = {
                    "worst": round(float(every.min()), 4), "mean": round(float(every.mean()), 4),
                    "worst_tuning_seeds": round(float(every[: args.held_out].min()), 4),
                    "worst_held_out_seeds": round(float(every[args.held_out :].min()), 4),
                    "worst_from_episode_2": round(float(later.min()), 4),
                }
            print(setting, task, {n: results[n][f"{setting} {task}"]["worst"] for n in configs}, flush=True)
    command = bench_command(argv)
    lines = [f"`{command}`", "",
             (f"`colour_change` (`ColourChangeModel`) per configuration, on the streams of `bench/mask_quality.py` "
              f"({args.seeds} seeds per task; IoU pooled over each stream after its first {args.skip} frames). "
              f"Each cell: worst over all seeds (worst over seeds 0-{args.held_out - 1} / over seeds "
              f"{args.held_out}-{args.seeds - 1}), mean; then the worst without each stream's first episode."), "",
             "| setting | task | " + " | ".join(f"{n} `{json.dumps(k)}`" for n, k in configs.items()) + " |",
             "|---|---|" + "---|" * len(configs)]
    for key in results[next(iter(configs))]:
        cells = [results[n][key] for n in configs]
        lines.append(f"| {key.replace(' ', ' | ')} | " + " | ".join(
            f"{c['worst']:.3f} ({c['worst_tuning_seeds']:.3f} / {c['worst_held_out_seeds']:.3f}), {c['mean']:.3f}; "
            f"{c['worst_from_episode_2']:.3f}" for c in cells) + " |")
    write_results(output_stem(args), {"command": command, "configs": configs, "results": results}, lines)


if __name__ == "__main__":
    main()
