"""Evaluate checkpoints over DMControl-GB's modes and the CVDMC grid (the paper's Tables 1 and 3).

``--ckpt`` takes agent checkpoints (``<run_dir>/checkpoint.pt``) and exported policies
(``recipes/export_policy.py``: encoder and actor only) alike. Each checkpoint (one per training seed) is evaluated with the deterministic policy for ``--episodes`` episodes per
mode (DMC-GB's final evaluation: 100) on a test env seeded with train seed + 42 (DMC-GB). Each video level shows
its own clip set, walked in order (one clip per episode): DMC-GB's data root (``--dmcgb-root``: ``video_easy/``,
``video_hard/``, ``color_easy.pt``, ``color_hard.pt``; ``make data`` fetches it), a folder per level
(``--video-easy-dir``, ``--video-hard-dir``, ``--color-dir``), or the embedded defaults (held-out photographs, the
seeded noise model). A checkpoint whose augmentation trained on files a video mode would show is refused before
anything runs. Writes, under ``--out``: ``episodes.csv`` (per-episode returns and the sources of each mode),
``summary.md`` (mean ± std over seeds of the per-seed mean, and the source of each mode) and ``summary.png``.

Usage:
    python recipes/eval_cvdmc.py --ckpt runs/walker/seed*/final.pt --dmcgb-root ../shared/data/dmcgb \\
        --out results/eval/walker
    python recipes/eval_cvdmc.py --ckpt a.pt --looks train,cvdmc --episodes 2 --max-steps 20  # smoke
    python recipes/eval_cvdmc.py --ckpt results/policies/cartpole-swingup/pqda-s0.pt --episodes 10 \\
        --dmcgb-root ../shared/data/dmcgb --out results/eval/pqda-s0   # a published policy
"""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

from tqdm import tqdm

from torchrl_pqda.envs.look_plugins import load_look_modules
from torchrl_pqda.envs.looks import CVDMC_MODES, DMCGB_MODES, modes_from_arg
from torchrl_pqda.evaluation import (
    TEST_SEED_OFFSET,
    bar_chart,
    evaluate,
    markdown_table,
    mode_env_factory,
    summarise,
    write_csv,
)
from torchrl_pqda.evaluation.sources import EvalSources, check_disjoint, sources_table, training_frames
from torchrl_pqda.runner.config import preset_of

DEFAULT_MODES = ",".join(("train", *DMCGB_MODES, *CVDMC_MODES))


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ckpt", nargs="+", required=True, help="checkpoints or exported policy files, or globs (one per training seed)")
    p.add_argument("--looks", default=DEFAULT_MODES, help="comma-separated looks or groups (dmcgb, cvdmc, distracting_cs, all)")
    p.add_argument("--look-module", action="append", default=[],
                   help="a look file or module to import first, which registers looks of its own (repeatable)")
    p.add_argument("--episodes", type=int, default=100, help="episodes per mode and checkpoint (DMC-GB: 100)")
    p.add_argument("--dmcgb-root", default=None,
                   help="DMC-GB data root: video_easy/, video_hard/, color_easy.pt, color_hard.pt (make data)")
    p.add_argument("--video-easy-dir", default=None, help="clip folder of video_easy (overrides the root's)")
    p.add_argument("--video-hard-dir", default=None, help="clip folder of video_hard (overrides the root's)")
    p.add_argument("--distracting-cs-dir", default=None,
                    help="clip folder of the distracting_cs backgrounds (DAVIS 2017's JPEGImages/480p)")
    p.add_argument("--color-dir", default=None, help="folder with color_easy.pt / color_hard.pt (overrides the root)")
    p.add_argument("--seed-offset", type=int, default=TEST_SEED_OFFSET, help="test env seed = train seed + this")
    p.add_argument("--num-envs", type=int, default=1, help="parallel envs per mode")
    p.add_argument("--max-steps", type=int, default=100_000, help="truncate episodes (smoke runs only)")
    p.add_argument("--render-quality", default=None, choices=["standard", "fast"], help="override the config's")
    p.add_argument("--device", default="cpu")
    p.add_argument("--precision", default=None, choices=["fp32", "bf16", "auto"],
                   help="encoder precision (default: the checkpoint's, resolved on this machine)")
    p.add_argument("--out", default="runs/eval")
    args = p.parse_args(argv)
    command = "python recipes/eval_cvdmc.py " + " ".join(sys.argv[1:] if argv is None else argv)

    from torchrl_pqda.runner.checkpoint import load_policy

    sources = EvalSources.from_paths(args.dmcgb_root, video_easy_dir=args.video_easy_dir,
                                     video_hard_dir=args.video_hard_dir, color_dir=args.color_dir,
                                     distracting_cs_dir=args.distracting_cs_dir)
    paths = sorted({f for pattern in args.ckpt for f in (glob.glob(pattern) or [pattern])})
    load_look_modules(args.look_module)
    modes = modes_from_arg(args.looks)
    loaded = [(path, *load_policy(path, device=args.device, precision=args.precision)) for path in paths]
    trained_on: set[str] = set()
    for path, _policy, cfg in loaded:  # every checkpoint is checked before any episode runs
        frames = training_frames(cfg)
        check_disjoint({f"{path}'s {k}": v for k, v in frames.items()}, sources, modes)
        trained_on |= {f"{k} = {v.describe()}" for k, v in frames.items()}
    few_clips = sources.too_few_clips(modes, args.episodes)  # a video mean over a few clips is theirs, not the level's
    for warning in few_clips:
        print(f"warning: {warning}", file=sys.stderr)
    records: list[dict] = []
    with tqdm(total=len(paths) * len(modes) * args.episodes, desc="eval", unit="ep") as bar:
        for path, policy, cfg in loaded:
            make = mode_env_factory(cfg["env"], sources=sources, num_envs=args.num_envs,
                                    render_quality=args.render_quality)
            bar.set_postfix_str(f"{Path(path).name} seed {cfg['seed']}")
            records += evaluate(
                policy, make, modes, args.episodes, cfg["seed"] + args.seed_offset, checkpoint=str(path),
                preset=preset_of(cfg) or "", task=cfg["env"]["task"], train_seed=cfg["seed"],
                sources=sources, max_steps=args.max_steps, progress=bar.update,
            )
    out = Path(args.out)
    rows = summarise(records)
    write_csv(records, out / "episodes.csv")
    table = markdown_table(rows)
    warnings = "".join(f"Warning: {w}\n\n" for w in few_clips)
    (out / "summary.md").write_text(
        f"`{command}`\n\nCheckpoints: {', '.join(paths)}\n\n{table}\n\n"
        f"Test sources (video clips walked in order, one per episode):\n\n{sources_table(records)}\n\n{warnings}"
        f"Training backgrounds (the checkpoints' augmentation): {'; '.join(sorted(trained_on)) or 'none'}\n"
    )
    bar_chart(rows, out / "summary.png", title=f"{len(paths)} checkpoint(s), {args.episodes} episodes per mode")
    print(table)
    print(sources_table(records))
    print(f"wrote {out / 'episodes.csv'}, {out / 'summary.md'}, {out / 'summary.png'}")
    return records


if __name__ == "__main__":
    main()
