"""Replay-buffer layouts side by side: bytes per stored transition and ms to sample a batch of stacks.

Usage:
    .venv/bin/python -m bench.buffer_memory [--steps 5000] [--workers 2] [--episode-steps 125] [--batch 128]
        [--rounds 20] [--threads 1] [--out results/bench/buffer_memory]

The same synthetic transitions (84x84 RGB frames and masks, frame stack 3, ``--workers`` env streams of
episodes of ``--episode-steps`` steps) go into each layout, on memmap files in a temporary folder on disk:

- ``stacked``: the buffer before the frame-stack storage (``TensorDictReplayBuffer`` over ``LazyMemmapStorage``): current and
  next 9-channel stacks and 3-channel masks;
- ``frames-once``: ``make_replay_buffer`` (``torchrl_pqda.data``): one frame and mask per step, stacks gathered
  by index;
- ``torchrl CatFrames+SliceSampler``: ``CatFrames.make_rb_transform_and_sampler`` (torchrl 0.14): single
  current and next frames stored, stacks rebuilt over sampled slices of 3 steps;
- ``torchrl compact_obs``: what ``Collector(compact_obs=True)`` stores (current stacks only), sampled as slices
  of 2 steps with ``NextStateReconstructor`` (the second step of each slice only provides the next stack).

Bytes per transition are the memmap files' sizes divided by the transitions stored (the files are sized to
exactly what is stored). Sampling is timed round-robin (one ``sample()`` per layout per round, medians), the
batch always ``--batch`` transitions with current and next stacks of pixels and masks. The machine is shared:
compare the ratios, not the milliseconds. Writes ``<out>.md`` and ``<out>.json``.
"""

from __future__ import annotations

import argparse
import tempfile
import warnings
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.data import LazyMemmapStorage, ReplayBuffer, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import SliceSampler
from torchrl.envs import CatFrames
from torchrl.envs.transforms import NextStateReconstructor

from bench._timing import add_output, bench_command, output_stem, time_round_robin, write_results
from torchrl_pqda.data import make_replay_buffer

K = 3  # frame stack
SIZE = 84


def synthetic_streams(workers: int, steps: int, episode_steps: int, seed: int = 0) -> TensorDict:
    """``[workers, steps]`` transitions with CatFrames(padding="same") stacks and single frames alongside."""
    g = torch.Generator().manual_seed(seed)
    episodes = -(-steps // episode_steps)
    frames = torch.randint(0, 256, (workers, episodes, episode_steps + 1, 3, SIZE, SIZE), dtype=torch.uint8,
                           generator=g)
    masks = torch.randint(0, 2, (workers, episodes, episode_steps + 1, 1, SIZE, SIZE), dtype=torch.uint8,
                          generator=g)
    t = torch.arange(episode_steps)
    now = torch.stack([(t - d).clamp(min=0) for d in range(K - 1, -1, -1)], 1)  # [T, K] frame of each slot
    nxt = torch.stack([(t + 1 - d).clamp(min=0) for d in range(K - 1, -1, -1)], 1)

    def stack(x, idx):  # [W, E, T+1, c, H, W] -> [W, E * T, K * c, H, W]
        out = x[:, :, idx]  # [W, E, T, K, c, H, W]
        return out.flatten(3, 4).flatten(1, 2)[:, :steps]

    action_dim, n = 6, workers * episodes * episode_steps
    done = (t == episode_steps - 1).repeat(episodes)[:steps].expand(workers, steps).unsqueeze(-1)
    traj = (torch.arange(workers).view(-1, 1) * episodes + torch.arange(steps).view(1, -1) // episode_steps)
    return TensorDict(
        pixels=stack(frames, now), mask=stack(masks, now),
        frame=frames[:, :, :-1].flatten(1, 2)[:, :steps], frame_mask=masks[:, :, :-1].flatten(1, 2)[:, :steps],
        action=torch.rand(n, action_dim, generator=g)[: workers * steps].view(workers, steps, action_dim),
        traj=traj,
        next=TensorDict(
            pixels=stack(frames, nxt), mask=stack(masks, nxt),
            frame=frames[:, :, 1:].flatten(1, 2)[:, :steps], frame_mask=masks[:, :, 1:].flatten(1, 2)[:, :steps],
            reward=torch.rand(workers, steps, 1, generator=g), done=done.clone(), terminated=torch.zeros_like(done),
            batch_size=[workers, steps],
        ),
        batch_size=[workers, steps],
    )


SMALL = ("action", ("next", "reward"), ("next", "done"), ("next", "terminated"))


def build(layout: str, data: TensorDict, batch: int, scratch: str):
    """The layout's buffer filled with ``data`` and a function drawing one batch of ``batch`` transitions."""
    workers, steps = data.shape
    per_worker = list(data.unbind(0))  # torchrl's slice samplers want each trajectory contiguous
    if layout == "stacked":
        rb = TensorDictReplayBuffer(storage=LazyMemmapStorage(workers * steps, scratch_dir=scratch), batch_size=batch)
        rb.extend(data.select("pixels", "mask", ("next", "pixels"), ("next", "mask"), *SMALL).reshape(-1))
        return rb, rb.sample
    if layout == "frames-once":
        episodes = int(data["next", "done"][:, :-1].sum()) + workers  # each episode has a first-frame row
        rb = make_replay_buffer(workers * steps + episodes, batch, frame_keys=["pixels", "mask"], frame_stack=K,
                                scratch_dir=scratch)
        rb.extend(data.select("pixels", "mask", ("next", "pixels"), ("next", "mask"), *SMALL))
        return rb, rb.sample
    if layout == "torchrl CatFrames+SliceSampler":
        cat = CatFrames(N=K, dim=-3, in_keys=["frame", "frame_mask"], out_keys=["pixels", "mask"], reset_key="_reset")
        transform, sampler = cat.make_rb_transform_and_sampler(batch, traj_key="traj", strict_length=True)
        # a plain ReplayBuffer, as torchrl's docstring: the transform returns fewer rows than the sampler drew
        rb = ReplayBuffer(storage=LazyMemmapStorage(workers * steps, scratch_dir=scratch),
                          sampler=sampler, transform=transform, batch_size=batch)
        for stream in per_worker:
            rb.extend(stream.select("frame", "frame_mask", ("next", "frame"), ("next", "frame_mask"), "traj", *SMALL))
        return rb, rb.sample
    if layout == "torchrl compact_obs":
        rb = TensorDictReplayBuffer(
            storage=LazyMemmapStorage(workers * steps, scratch_dir=scratch),
            sampler=SliceSampler(slice_len=2, traj_key="traj"),
            transform=NextStateReconstructor(["pixels", "mask"], traj_key="traj", fill_value=0),
            batch_size=2 * batch,
        )
        for stream in per_worker:
            rb.extend(stream.select("pixels", "mask", "traj", *SMALL))
        return rb, lambda: rb.sample()[::2]  # the first step of each slice is the transition
    raise ValueError(layout)


LAYOUTS = ("stacked", "frames-once", "torchrl CatFrames+SliceSampler", "torchrl compact_obs")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2500, help="steps per worker")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--episode-steps", type=int, default=125, help="agent steps per episode (cartpole: 125)")
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--threads", type=int, default=1)
    add_output(parser, "results/bench", "buffer_memory")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore", message="The last dimension of the tensordict should be marked as 'time'")
    command = bench_command()
    data = synthetic_streams(args.workers, args.steps, args.episode_steps)
    transitions = args.workers * args.steps
    rows, fns = [], {}
    with tempfile.TemporaryDirectory(prefix="buffer_bench_") as tmp:  # on disk (/tmp here), not /dev/shm
        for layout in LAYOUTS:
            scratch = Path(tmp) / layout.replace(" ", "_")
            rb, sample = build(layout, data, args.batch, str(scratch))
            out = sample()
            assert out["pixels"].shape == out["next", "pixels"].shape == (args.batch, 3 * K, SIZE, SIZE), layout
            assert out["mask"].shape == out["next", "mask"].shape == (args.batch, K, SIZE, SIZE), layout
            size = sum(f.stat().st_size for f in scratch.rglob("*") if f.is_file())
            rows.append({"layout": layout, "bytes_per_transition": size / transitions, "stored_rows": len(rb)})
            fns[layout] = sample
        # the CatFrames transform is ~100x slower than the others: fewer rounds of it, with its own baseline
        slow = "torchrl CatFrames+SliceSampler"
        fast_t = time_round_robin({k: v for k, v in fns.items() if k != slow}, rounds=args.rounds)
        slow_t = time_round_robin({"stacked": fns["stacked"], slow: fns[slow]}, rounds=max(2, args.rounds // 10))
    for row in rows:
        src = slow_t if row["layout"] == slow else fast_t
        row["sample_ms"] = src[row["layout"]] * 1e3
        row["sample_ratio_to_stacked"] = src[row["layout"]] / src["stacked"]
        row["bytes_ratio_to_stacked"] = row["bytes_per_transition"] / rows[0]["bytes_per_transition"]
    result = {"command": command, "threads": torch.get_num_threads(),
              "workers": args.workers, "steps_per_worker": args.steps, "episode_steps": args.episode_steps,
              "batch": args.batch, "rounds": args.rounds, "rows": rows}
    lines = [
        f"`{command}`",
        "",
        (f"{transitions} transitions ({args.workers} workers x {args.steps} steps, episodes of "
         f"{args.episode_steps} steps), 84x84 RGB + mask, frame stack 3, memmap files on disk (page-cached); "
         f"batch {args.batch}; torch {torch.__version__}, {torch.get_num_threads()} thread(s); medians of "
         f"{args.rounds} round-robin rounds ({max(2, args.rounds // 10)} for the CatFrames row, against its own "
         "stacked baseline). Shared machine: read the ratios."),
        "",
        "| layout | kB / transition | x stacked | sample ms | x stacked |",
        "|---|---:|---:|---:|---:|",
        *(f"| {r['layout']} | {r['bytes_per_transition'] / 1000:.1f} | {r['bytes_ratio_to_stacked']:.3f} | "
          f"{r['sample_ms']:.1f} | {r['sample_ratio_to_stacked']:.2f} |" for r in rows),
        "",
        "At these bytes per transition, 500k transitions (DMControl-GB's buffer) take "
        + ", ".join(f"{r['layout']} {r['bytes_per_transition'] * 5e5 / 1e9:.1f} GB" for r in rows)
        + f" (episodes of {args.episode_steps} steps).",
    ]
    write_results(output_stem(args), result, lines)


if __name__ == "__main__":
    main()
