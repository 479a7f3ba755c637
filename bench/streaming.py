"""A streamed image folder against the decoded-once pool: cost per batch of 128 backgrounds and the update's wait.

On a generated folder of small JPEGs in category subfolders (Places365's layout; ``--files``, made in a temporary
folder, deleted after): per batch of ``--batch`` samples x 3 stacked frames, the median time of FBDA's background
draw and gather from the pool (``ImageFolderBackground``) and from the stream (``StreamingImageBackground``) with
0 workers (decoded in the caller: the decode cost) and with ``--workers`` worker processes while the caller sleeps
``--update-ms`` between batches, as an update would (the wait is what the update would lose). Writes
``<out>.md`` and ``<out>.json``.

With ``--clips DIR`` (a clip folder) it compares the clip sources instead: the folder decoded whole at start
(``VideoFolderBackground``) against its stream through a cache of ``STREAM_CLIPS`` clips
(``StreamingVideoBackground``): start time, pool memory, cost per batch and the update's wait.

    python -m bench.streaming --files 5000 --batch 128 --workers 2 --update-ms 150
    python -m bench.streaming --clips ../shared/data/dmcgb/video_hard --rounds 64 --name streaming_clips
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import torch

from bench._timing import add_output, bench_command, output_stem, write_results
from torchrl_pqda.data.backgrounds import STREAM_CLIPS, ImageFolderBackground, VideoFolderBackground
from torchrl_pqda.data.streaming import StreamingImageBackground, StreamingVideoBackground
from torchrl_pqda.media import FrameSource


def _folder(root: Path, files: int, side: int) -> tuple[Path, float]:
    """Photo-like JPEGs (smooth colour fields with fine grain: about Places365's file size, where pure noise
    would be several times larger and slower to decode); returns the folder and the mean file size in kB."""
    rng = np.random.default_rng(0)
    total = 0
    for i in range(files):
        folder = root / f"category{i % 50}"
        folder.mkdir(parents=True, exist_ok=True)
        coarse = rng.integers(0, 256, (8, 8, 3), dtype=np.uint8)
        img = cv2.resize(coarse, (side, side), interpolation=cv2.INTER_CUBIC)
        img = np.clip(img.astype(np.int16) + rng.integers(-12, 13, img.shape), 0, 255).astype(np.uint8)
        path = folder / f"{i:06d}.jpg"
        cv2.imwrite(str(path), img)
        total += path.stat().st_size
    return root, total / files / 1e3


def _per_batch(src, batch: int, rounds: int, pause: float) -> tuple[float, float]:
    """Median seconds of one draw + gather, and the mean wait per draw (streamed sources)."""
    g, times = torch.Generator().manual_seed(0), []
    src.take(src.draw(batch, 3, g), 84)  # warm-up (the workers' first batches)
    wait0, draws0 = getattr(src, "wait_seconds", 0.0), getattr(src, "draws", 0)
    for _ in range(rounds):
        time.sleep(pause)
        t0 = time.perf_counter()
        src.take(src.draw(batch, 3, g), 84)
        times.append(time.perf_counter() - t0)
    draws = getattr(src, "draws", 0) - draws0
    return statistics.median(times), (getattr(src, "wait_seconds", 0.0) - wait0) / max(draws, 1)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--files", type=int, default=5000)
    p.add_argument("--side", type=int, default=256, help="side of each generated JPEG (Places365's: 256)")
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--update-ms", type=float, default=150.0, help="the pause between batches, as an update's")
    p.add_argument("--rounds", type=int, default=20)
    p.add_argument("--clips", default=None, help="a clip folder: compare the clip sources on it instead")
    add_output(p, "results/bench", "streaming")
    args = p.parse_args()
    torch.set_num_threads(1)
    command = bench_command()
    load = os.getloadavg()[0]  # other work on the cores slows the workers: said in the table
    if args.clips:
        return _clips(args, command, load)
    with tempfile.TemporaryDirectory() as tmp:
        root, kb = _folder(Path(tmp), args.files, args.side)
        rows = []
        pool = ImageFolderBackground(root, pool_size=512, size=84)
        rows.append(("pool (512 crops decoded once)", *_per_batch(pool, args.batch, args.rounds, 0.0)))
        inline = StreamingImageBackground(root, size=84, batch=args.batch, workers=0)
        rows.append(("stream, 0 workers (decoded in the update's thread)",
                     *_per_batch(inline, args.batch, max(3, args.rounds // 4), 0.0)))
        streamed = StreamingImageBackground(root, size=84, batch=args.batch, workers=args.workers)
        rows.append((f"stream, {args.workers} workers, {args.update_ms:.0f} ms update between batches",
                     *_per_batch(streamed, args.batch, args.rounds, args.update_ms / 1e3)))
        streamed.close()
    base = rows[0][1]
    setting = (f"{args.files} JPEGs of {args.side}x{args.side} ({kb:.0f} kB each on average) in 50 category folders; "
               f"batches of {args.batch} samples x 3 frames at 84x84 (static motion); medians of {args.rounds} "
               f"batches, one torch thread; load average {load:.1f} on {os.cpu_count()} cores at the start (other "
               "processes slow the decoding workers): compare within the table.")
    lines = [f"`{command}`", "", setting, "",
             "| source | ms per batch | x the pool | update's wait per batch (ms) |", "|---|---:|---:|---:|",
             *(f"| {name} | {t * 1e3:.1f} | {t / base:.1f} | {w * 1e3:.1f} |" for name, t, w in rows)]
    write_results(output_stem(args), {"command": command, "files": args.files, "file_kb": kb, "batch": args.batch,
                             "workers": args.workers, "load_average": load,
                             "rows": [{"source": n, "seconds": t, "wait_seconds": w} for n, t, w in rows]}, lines)


def _clips(args, command: str, load: float) -> None:
    clips, rows = FrameSource.clips(args.clips), []
    for name, build in (("decoded whole at start (VideoFolderBackground)",
                         lambda: VideoFolderBackground(clips, size=84)),
                        (f"streamed, {STREAM_CLIPS} clips cached, {args.workers} workers (StreamingVideoBackground)",
                         lambda: StreamingVideoBackground(clips, size=84, cache_clips=STREAM_CLIPS,
                                                          refresh_every=STREAM_CLIPS, workers=args.workers))):
        t0 = time.perf_counter()
        src = build()
        start = time.perf_counter() - t0
        per_batch, wait = _per_batch(src, args.batch, args.rounds, args.update_ms / 1e3)
        rows.append((name, start, src.pool.numel() / 2**20, per_batch, wait))
        getattr(src, "close", lambda: None)()
    setting = (f"{clips.describe()}, at 84x84; batches of {args.batch} samples x 3 consecutive frames "
               f"(motion video), medians of {args.rounds} batches with {args.update_ms:.0f} ms between them (the "
               f"stream replaces a clip every {STREAM_CLIPS} batches); one torch thread; load average {load:.1f} on "
               f"{os.cpu_count()} cores at the start.")
    lines = [f"`{command}`", "", setting, "",
             "| source | start (s) | pool (MB) | ms per batch | update's wait per batch (ms) |",
             "|---|---:|---:|---:|---:|",
             *(f"| {n} | {st:.1f} | {mb:.0f} | {t * 1e3:.1f} | {w * 1e3:.1f} |" for n, st, mb, t, w in rows)]
    write_results(output_stem(args), {"command": command, "clips": args.clips, "batch": args.batch,
                                      "load_average": load,
                                      "rows": [{"source": n, "start_seconds": st, "pool_mb": mb, "seconds": t,
                                                "wait_seconds": w} for n, st, mb, t, w in rows]}, lines)


if __name__ == "__main__":
    main()
