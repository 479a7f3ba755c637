"""Mask quality: IoU of each GMMMaskTransform method against MuJoCo's segmentation, over seeds, and its cost.

Settings (``--settings``):

* ``dmcgb``: the five DMC tasks at DMControl-GB's action repeat (cartpole 8, finger 2, others 4);
* ``ar1``: the same tasks at one physics step per frame (``action_repeat=1``: little motion between frames);
* ``robot``: robot-reach and robot-peg_in_box (their own 20 substeps per action), whose target and box are
  re-placed at each reset and still within an episode.

For each setting, task and seed, one env (``make_env``, standard rendering, 84x84, uniform random actions seeded
by the seed) plays ``--episodes`` episodes of up to ``--steps`` agent steps (``--robot-episodes`` full 50-step
episodes on the robot tasks), resetting between them; ``GTMaskTransform`` writes the ground truth. Every method
then sees that one stream in order, as one env's ``GMMMaskTransform`` (``warmup_frames=0``, the model kept across
episodes: what ``on_reset="keep"`` does inside the env). The first ``--skip`` frames of the stream are not scored.
IoU is pooled over frames (sum of intersections / sum of unions), per seed and per episode; tables give the mean
and the worst over seeds.

Cost: each stream, once recorded, is a fixed frame sequence; it is replayed ``--rounds`` times into fresh
transforms, the methods called in turn on each frame, and each frame's time is the least over the replays (a
call that the OS preempted or another process slowed loses to a clean one). ms/frame is that least time of the
transform call (what a user pays), with the thread's CPU time likewise, the mean of all calls (what the load
gave) and the ratio to ``mog2`` (OpenCV's MOG2, the paper's mask). The load average is written with them.

``--frames DIR`` keeps the recorded streams (frames, ground truth, episode index): a rerun reads them instead
of rendering again, so it scores and times the very same frames.

    python -m bench.mask_quality --threads 1 --seeds 9 --frames runs/mask_frames  # results/masks/quality.{md,json}, grid.png
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from bench._timing import bench_command, write_results
from torchrl_pqda.envs import make_env, pixel_physics
from torchrl_pqda.transforms import GMMMaskTransform, GTMaskTransform
from torchrl_pqda.transforms.gt_mask import segmentation_mask

DMC = ["cartpole-swingup", "finger-spin", "walker-stand", "walker-walk", "cheetah-run"]
ROBOT = ["robot-reach", "robot-peg_in_box"]
SETTINGS = {  # name -> (tasks, action_repeat (None: the task's DMControl-GB value), what it is)
    "dmcgb": (DMC, None, "DMControl-GB's action repeat"),
    "ar1": (DMC, 1, "one physics step per frame"),
    "robot": (ROBOT, None, "robot tasks, objects re-placed at each reset"),
}
METHODS = ["colour_change", "colour", "mog2"]
BASELINE = "mog2"


def collect(task: str, seed: int, episodes: int, steps: int, action_repeat: int | None):
    """Frames ``[N, 3, 84, 84]``, GT masks ``[N, 84, 84]`` and episode index ``[N]`` of one env's stream."""
    env = make_env(task, seed=seed, frame_stack=1, action_repeat=action_repeat, mask=GTMaskTransform())
    torch.manual_seed(seed)  # the random action sequence
    frames, gts, episode = [], [], []
    for ep in range(episodes):
        td = env.rollout(steps)  # resets first, stops at the episode's end
        frames.append(torch.cat([td["pixels"][:1], td["next", "pixels"]]))
        gts.append(torch.cat([td["mask"][:1], td["next", "mask"]])[:, 0])
        episode.append(torch.full((len(frames[-1]),), ep))
    t0 = time.perf_counter()
    for _ in range(10):
        segmentation_mask(pixel_physics(env), 84, 84, 0)
    seg_ms = (time.perf_counter() - t0) / 10 * 1e3
    env.close()
    return torch.cat(frames), torch.cat(gts), torch.cat(episode), seg_ms


def run_methods(frames: torch.Tensor, methods: list[str], rounds: int):
    """Each method's masks of the stream, and its per-frame seconds (wall and thread CPU), min over ``rounds``.

    Each round replays the stream into fresh transforms, the methods called in turn on each frame; a frame's
    time is the least over the rounds (a call the OS preempted or another process slowed loses to a clean one).
    """
    masks = {m: [] for m in methods}
    wall = {m: np.full(len(frames), np.inf) for m in methods}
    cpu = {m: np.full(len(frames), np.inf) for m in methods}
    total = dict.fromkeys(methods, 0.0)  # wall seconds of every call, for the loaded mean
    for r in range(rounds):
        transforms = {m: GMMMaskTransform(method=m, warmup_frames=0) for m in methods}
        for i, frame in enumerate(frames):
            for m, t in transforms.items():
                td = TensorDict(pixels=frame, batch_size=[])
                c0, t0 = time.thread_time(), time.perf_counter()
                out = t(td)["mask"][0]
                t1, c1 = time.perf_counter(), time.thread_time()
                wall[m][i], cpu[m][i] = min(wall[m][i], t1 - t0), min(cpu[m][i], c1 - c0)
                total[m] += t1 - t0
                if r == 0:
                    masks[m].append(out)
    times = {m: {"wall_min": float(wall[m].sum()), "cpu_min": float(cpu[m].sum()), "wall_all": total[m] / rounds}
             for m in methods}
    return {m: torch.stack(v) for m, v in masks.items()}, times


def stream_seed(s: int, task_index: int) -> int:
    """The seed of a setting's ``s``-th stream of its ``task_index``-th task: tasks sharing a model (walker-stand,
    -walk) get other action sequences."""
    return 1000 * s + task_index


def stream_path(cache: Path, setting: str, task: str, seed: int, episodes: int, steps: int) -> Path:
    """Where ``stream`` records a stream under ``cache``."""
    return cache / f"{setting}_{task}_seed{seed}_{episodes}x{steps}.pt"


def stream(cache: Path | None, setting: str, task: str, seed: int, episodes: int, steps: int, action_repeat):
    """``collect``'s stream, read from ``cache`` when recorded there before (else recorded, and saved there)."""
    path = None if cache is None else stream_path(cache, setting, task, seed, episodes, steps)
    if path is not None and path.exists():
        d = torch.load(path)
        return d["frames"], d["gts"], d["episode"], d.get("segmentation_render_ms")
    frames, gts, episode, seg_ms = collect(task, seed, episodes, steps, action_repeat)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save({"frames": frames, "gts": gts, "episode": episode, "segmentation_render_ms": seg_ms}, path)
    return frames, gts, episode, seg_ms


def iou(pred: torch.Tensor, gt: torch.Tensor) -> float:
    p, g = pred.bool(), gt.bool()
    return (p & g).sum().item() / max((p | g).sum().item(), 1)


def score(pred: torch.Tensor, gt: torch.Tensor, episode: torch.Tensor, skip: int) -> tuple[float, list[float]]:
    """Pooled IoU over the scored frames, and per episode."""
    scored = torch.arange(len(gt)) >= skip
    per = [iou(pred[scored & (episode == e)], gt[scored & (episode == e)]) for e in range(int(episode.max()) + 1)]
    return iou(pred[scored], gt[scored]), per


def summary(values: list[float]) -> dict[str, float]:
    return {"mean": round(float(np.mean(values)), 3), "worst": round(float(np.min(values)), 3)}


def draw_grid(shows: list, methods: list[str], path: Path) -> None:
    """Frames, each method's mask and the ground truth at four moments of one stream per setting and task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = ["frame", *methods, "GT"]
    fig, axes = plt.subplots(len(names) * len(shows), 4, figsize=(6, 1.5 * len(names) * len(shows)), squeeze=False)
    for r, (label, frames, masks, gts) in enumerate(shows):
        for c in range(frames.shape[0]):
            panels = [frames[c].permute(1, 2, 0).numpy(), *(masks[m][c].numpy() for m in methods), gts[c].numpy()]
            for k, (img, name) in enumerate(zip(panels, names)):
                ax = axes[len(names) * r + k, c]
                ax.imshow(img, cmap=None if k == 0 else "gray", vmin=0, vmax=None if k == 0 else 1)
                ax.set_xticks([]), ax.set_yticks([])
                if c == 0:
                    ax.set_ylabel(f"{label}\n{name}" if k == 0 else name, fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settings", default=",".join(SETTINGS), help=f"comma-separated, of {list(SETTINGS)}")
    ap.add_argument("--tasks", default=None, help="comma-separated subset of each setting's tasks")
    ap.add_argument("--methods", default=",".join(METHODS), help=f"comma-separated, of {METHODS}")
    ap.add_argument("--seeds", type=int, default=3, help="seeds (action sequences and initial states) per task")
    ap.add_argument("--episodes", type=int, default=3, help="episodes per seed (DMC settings)")
    ap.add_argument("--steps", type=int, default=100, help="agent steps per episode at most (DMC settings)")
    ap.add_argument("--robot-episodes", type=int, default=6, help="episodes per seed (robot: 50 steps each)")
    ap.add_argument("--skip", type=int, default=10, help="first frames of each stream not scored (warm-up)")
    ap.add_argument("--threads", type=int, default=1, help="torch and OpenCV threads")
    ap.add_argument("--rounds", type=int, default=5, help="replays of each stream for the cost (min per frame)")
    ap.add_argument("--frames", type=Path, default=None,
                    help="folder of recorded streams: read when there, else recorded and saved there")
    ap.add_argument("--out", type=Path, default=Path("results/masks"))
    args = ap.parse_args(argv)
    settings = args.settings.split(",")
    methods = args.methods.split(",")
    for name, known in (("setting", SETTINGS), ("method", METHODS)):
        unknown = [v for v in (settings if name == "setting" else methods) if v not in known]
        if unknown:
            raise SystemExit(f"unknown {name}(s) {unknown}; known: {list(known)}")
    if BASELINE not in methods:
        methods.append(BASELINE)  # the cost ratios need it
    torch.set_num_threads(args.threads)
    import cv2

    cv2.setNumThreads(args.threads)
    only = set(args.tasks.split(",")) if args.tasks else None
    known = {t for setting in settings for t in SETTINGS[setting][0]}
    if only is not None and not only <= known:
        raise SystemExit(f"--tasks {sorted(only - known)} not in the settings {settings}: {sorted(known)}")
    load_start = os.getloadavg()
    t_start = time.time()

    results: dict = {}
    shows = []
    seconds = {m: {"wall_min": 0.0, "cpu_min": 0.0, "wall_all": 0.0} for m in methods}
    n_frames = 0
    for setting in settings:
        tasks, action_repeat, _ = SETTINGS[setting]
        episodes, steps = (args.robot_episodes, 50) if setting == "robot" else (args.episodes, args.steps)
        for i, task in enumerate(tasks):  # i: the task's place in the setting, whatever --tasks picks
            if only is not None and task not in only:
                continue
            rows = {m: {"iou": [], "per_episode": []} for m in methods}
            seg_ms = []
            for s in range(args.seeds):
                seed = stream_seed(s, i)
                frames, gts, episode, ms = stream(args.frames, setting, task, seed, episodes, steps, action_repeat)
                masks, secs = run_methods(frames, methods, args.rounds)
                if ms is not None:
                    seg_ms.append(ms)
                n_frames += len(frames)
                for m in methods:
                    for k, v in secs[m].items():
                        seconds[m][k] += v
                    total, per = score(masks[m], gts, episode, args.skip)
                    rows[m]["iou"].append(round(total, 3))
                    rows[m]["per_episode"].append([round(v, 3) for v in per])
                if s == 0:
                    idx = np.linspace(args.skip, len(frames) - 1, 4).astype(int)
                    shows.append((f"{task}\n{setting}", frames[idx], {m: masks[m][idx] for m in methods}, gts[idx]))
            for m in methods:
                per = np.array(rows[m]["per_episode"])
                rows[m].update(summary(rows[m]["iou"]))
                rows[m]["per_episode_mean"] = [round(float(v), 3) for v in per.mean(0)]
                rows[m]["per_episode_worst"] = [round(float(v), 3) for v in per.min(0)]
            results.setdefault(setting, {})[task] = {
                "frames_per_seed": len(frames),
                "segmentation_render_ms": round(float(np.mean(seg_ms)), 2) if seg_ms else None, **rows,
            }
            print(setting, task, {m: (rows[m]["mean"], rows[m]["worst"]) for m in methods}, flush=True)

    ms = {m: {k: v / max(n_frames, 1) * 1e3 for k, v in seconds[m].items()} for m in methods}
    cost = {m: {"ms_per_frame": round(ms[m]["wall_min"], 3), "cpu_ms_per_frame": round(ms[m]["cpu_min"], 3),
                "loaded_ms_per_frame": round(ms[m]["wall_all"], 3),
                f"ratio_to_{BASELINE}": round(ms[m]["wall_min"] / ms[BASELINE]["wall_min"], 2)} for m in methods}
    meta = {
        "command": bench_command(argv),
        "seeds": args.seeds, "episodes": args.episodes, "steps_per_episode": args.steps,
        "robot_episodes": args.robot_episodes, "warmup_frames_skipped": args.skip, "policy": "uniform random",
        "render_quality": "standard", "image_size": 84, "threads": args.threads, "frames_masked": n_frames,
        "cost_rounds": args.rounds,
        "load_average_start": [round(v, 2) for v in load_start],
        "load_average_end": [round(v, 2) for v in os.getloadavg()], "wall_s": round(time.time() - t_start),
    }
    lines = [
        f"`{meta['command']}`", "",
        (f"Uniform random actions, standard rendering, 84x84, {args.seeds} seeds per task (action sequence and "
         f"initial state); DMC settings {args.episodes} episodes x up to {args.steps} agent steps, robot "
         f"{args.robot_episodes} episodes x 50 steps; one model per stream kept across episodes; the first "
         f"{args.skip} frames of each stream not scored. IoU pooled over frames against MuJoCo's segmentation "
         "(GTMaskTransform): mean / worst over seeds."), "",
    ]
    for setting, by_task in results.items():
        lines += [f"**{setting}**: {SETTINGS[setting][2]}", "",
                  "| task | " + " | ".join(f"{m} mean / worst" for m in methods) + " |",
                  "|---|" + "---|" * len(methods)]
        for task, r in by_task.items():
            lines.append(f"| {task} | " + " | ".join(f"{r[m]['mean']:.3f} / {r[m]['worst']:.3f}" for m in methods)
                         + " |")
        lines.append("")
    lines += ["Per episode (drift shows here): IoU of each episode, mean over seeds (worst).", "",
              "| setting | task | " + " | ".join(methods) + " |", "|---|---|" + "---|" * len(methods)]
    for setting, by_task in results.items():
        for task, r in by_task.items():
            cells = [" ".join(f"{a:.2f} ({b:.2f})" for a, b in zip(r[m]["per_episode_mean"], r[m]["per_episode_worst"]))
                     for m in methods]
            lines.append(f"| {setting} | {task} | " + " | ".join(cells) + " |")
    seg = [r["segmentation_render_ms"] for by_task in results.values() for r in by_task.values()]
    seg = [v for v in seg if v is not None]
    seg_line = f" A segmentation render (GT) took {np.mean(seg):.2f} ms when the streams were recorded." if seg else ""
    lines += ["", (f"Cost per 84x84 frame, the transform call: every stream replayed {args.rounds} times into fresh "
                   f"transforms, the methods called in turn on each frame, each frame's time the least over the "
                   f"replays ({n_frames} frames; {args.threads} thread; load average {meta['load_average_start'][0]} "
                   f"at the start, {meta['load_average_end'][0]} at the end, on 2 shared cores). ms/frame: that "
                   "least wall time, summed over frames; CPU: the thread's CPU time, likewise; loaded: the mean "
                   f"wall time of every call, what this load gave.{seg_line}"), "",
              f"| method | ms/frame | CPU ms/frame | loaded ms/frame | x {BASELINE} |", "|---|---:|---:|---:|---:|"]
    for m in methods:
        c = cost[m]
        lines.append(f"| {m} | {c['ms_per_frame']:.3f} | {c['cpu_ms_per_frame']:.3f} | "
                     f"{c['loaded_ms_per_frame']:.3f} | {c[f'ratio_to_{BASELINE}']:.2f} |")
    write_results(args.out / "quality", {"meta": meta, "cost": cost, "results": results}, lines)
    draw_grid(shows, methods, args.out / "grid.png")


if __name__ == "__main__":
    main()
