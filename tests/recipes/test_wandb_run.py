"""The recipe's smoke budget with ``logger.backend=wandb`` under ``WANDB_MODE=offline``, and the offline run read
back from the file ``wandb sync`` would upload: scalars, the mask image, the eval video, the config, the group."""

import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
wandb_pb2 = pytest.importorskip("wandb.proto.wandb_internal_pb2")


def read_records(path: Path) -> list:
    """The protobuf records of a ``run-*.wandb`` file: a 7-byte header (``:W&B``, magic 0xBEE1, version 0), then
    32 kB blocks of records, each a 7-byte header (crc32, length, type: full 1, first 2, middle 3, last 4)."""
    raw = path.read_bytes()
    assert struct.unpack("<4sHB", raw[:7]) == (b":W&B", 0xBEE1, 0)
    block, pos, records, parts = 32768, 7, [], b""
    while pos + 7 <= len(raw):
        left = block - pos % block
        _crc, length, kind = struct.unpack("<IHB", raw[pos:pos + 7]) if left >= 7 else (0, 0, 0)
        if left < 7 or (length == 0 and kind == 0):  # the block's zero padding
            pos += left
            continue
        data, pos = raw[pos + 7:pos + 7 + length], pos + 7 + length
        parts = data if kind in (1, 2) else parts + data
        if kind in (1, 4):
            record = wandb_pb2.Record()
            record.ParseFromString(parts)
            records.append(record)
    return records


@pytest.mark.slow
def test_an_offline_wandb_run_holds_what_the_recipe_logged(tmp_path):
    run_dir = tmp_path / "pqda-cartpole-swingup-s0"
    env = {**os.environ, "MUJOCO_GL": "egl", "WANDB_MODE": "offline", "WANDB_SILENT": "true"}
    cmd = [sys.executable, str(ROOT / "recipes" / "pqda_sac.py"), "budget=smoke", f"run_dir={run_dir}",
           "logger.backend=wandb", "logger.log_every=2", "augment.pool_size=8", "mask.report_every=1",
           "mask.report_steps=12", "eval.save_video=true", "eval.probe_steps=4"]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (offline,) = (run_dir / "wandb").glob("offline-run-*/run-*.wandb")  # what `wandb sync` uploads
    records = read_records(offline)
    run = next(r.run for r in records if r.WhichOneof("record_type") == "run")
    assert run.run_group == "pqda-cartpole-swingup" and run.display_name == run_dir.name  # a sweep's group
    config = {item.key for r in records if r.WhichOneof("record_type") in ("run", "config")
              for item in (r.run.config.update if r.WhichOneof("record_type") == "run" else r.config.update)}
    assert {"preset", "agent", "augment", "seed"} <= config
    logged = {item.key or "/".join(item.nested_key) for r in records if r.WhichOneof("record_type") == "history"
              for item in r.history.item}
    assert {"train/loss_qvalue", "train/loss_paqc", "eval/return_train", "mask/iou", "probe/ratio_own"} <= logged
    files = {f.path for r in records if r.WhichOneof("record_type") == "files" for f in r.files.files}
    assert any(p.startswith("media/images/mask/examples") for p in files)  # the mask-quality image
    assert any(p.startswith("media/videos/eval/video_train") for p in files)  # the eval video
