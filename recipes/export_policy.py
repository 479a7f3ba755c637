"""Export runs' policies (encoder and actor only, bf16 by default, at most 8 MB a file) with a manifest beside them.

Each source is a run dir or a checkpoint of ``recipes/pqda_sac.py``; each policy goes to
``<out>/<task>/<preset>-s<seed>.pt`` (or ``<out>/<name>`` for a single source), and its manifest entry (preset, seed,
frames, final train returns, the commit that trained it, the config, the file's size and sha256) into
``manifest.json`` in the same folder. ``recipes/eval_cvdmc.py --ckpt`` and ``make eval-cvdmc CKPT=`` take the
files as they take checkpoints.

Usage:
    python recipes/export_policy.py runs/study/pqda-s0 --out runs/policies --name pqda-s0.pt
    python recipes/export_policy.py runs/study/*-s*/ --out results/policies   # one file per run
    python recipes/export_policy.py runs/diag/per_frame/pqda-s1 --preset pqda_paper  # pqda_paper-s1.pt
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from torchrl_pqda.policy_export import DTYPES, MAX_BYTES, export_policy, update_manifest
from torchrl_pqda.runner.checkpoint import CHECKPOINT, read_checkpoint
from torchrl_pqda.runner.config import preset_of
from torchrl_pqda.runner.config_checks import ConfigError


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sources", nargs="+", help="run dirs or checkpoint files")
    p.add_argument("--out", default="results/policies", help="folder: policies go to <out>/<task>/<preset>-s<seed>.pt")
    p.add_argument("--name", default=None, help="one source only: its file is <out>/<name> instead")
    p.add_argument("--dtype", default="bf16", choices=sorted(DTYPES), help="how the weights are stored")
    p.add_argument("--max-mb", type=float, default=MAX_BYTES / 2**20, help="refuse files larger than this")
    p.add_argument("--finished-only", action="store_true",
                   help="skip runs whose checkpoint has fewer frames than their budget (collect.frames)")
    p.add_argument("--skip-current", action="store_true", help="skip a policy file newer than its checkpoint")
    p.add_argument("--force", action="store_true", help="replace an existing policy file (refused otherwise)")
    p.add_argument("--preset", default=None,
                   help="label the policies with this preset, refused unless it trains the same runs (a pqda run "
                        "with augment.motion=per_frame as pqda_paper); the manifest's trained_as keeps the run's")
    p.add_argument("--commit", default=None,
                   help="the commit that trained the run(s) (default: the checkpoint's, else the run dir's git HEAD)")
    args = p.parse_args(argv)
    if args.name and len(args.sources) > 1:
        p.error(f"--name names one file, got {len(args.sources)} sources: leave it out (each goes to its own)")
    command = "python recipes/export_policy.py " + " ".join(sys.argv[1:] if argv is None else argv)
    manifests = []
    for source in map(Path, args.sources):
        ckpt_path = source / CHECKPOINT if source.is_dir() else source
        ckpt = read_checkpoint(ckpt_path)
        cfg, frames = ckpt["cfg"], ckpt.get("counters", {}).get("frames")
        label = args.preset or preset_of(cfg)
        out = Path(args.out) / (args.name or Path(cfg["env"]["task"]) / f"{label}-s{cfg['seed']}.pt")
        if args.finished_only and (frames is None or frames < cfg["collect"]["frames"]):
            print(f"{ckpt_path}: {frames} of {cfg['collect']['frames']} frames, not finished: skipped")
            continue
        if args.skip_current and out.is_file() and out.stat().st_mtime > ckpt_path.stat().st_mtime:
            print(f"{ckpt_path}: {out} is newer, skipped")
            continue
        if out.exists() and not args.force:  # published policies are never replaced by accident
            p.error(f"{out} exists (from {ckpt_path}): pass --force to replace it and its manifest entry, or another "
                    "--out / --name")
        try:
            manifest = export_policy(ckpt_path, out, dtype=args.dtype, max_bytes=int(args.max_mb * 2**20),
                                     commit=args.commit, preset=args.preset) | {"command": command}
        except ConfigError as err:  # --preset names a preset that trains another run
            p.error(str(err))
        update_manifest(out.parent / "manifest.json", manifest)
        returns = manifest["final_train_return"]["eval_train"]
        print(f"{ckpt_path} -> {out}: {manifest['bytes'] / 2**20:.2f} MB, {manifest['frames']} frames, "
              f"last eval return {returns['return'] if returns else 'none'}, "
              f"trained by {manifest['trained_by']['commit']} ({manifest['trained_by']['source']})")
        manifests.append(manifest)
    return manifests


if __name__ == "__main__":
    main()
