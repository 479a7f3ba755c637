"""recipes/clip_table.py: a video mode's returns per clip subset, and presets paired on the same episodes."""

import csv
import runpy
from pathlib import Path

import pytest

MAIN = runpy.run_path(str(Path(__file__).resolve().parents[2] / "recipes" / "clip_table.py"))["main"]


def _episodes(path: Path, with_clip: bool) -> Path:
    """Two presets, two seeds, 4 clips walked from env seed 42 + seed: ``a`` scores 100 on clips 0-1 and 300 on
    2-3, ``b`` 10 less everywhere."""
    rows = []
    for preset, minus in (("a", 0), ("b", 10)):
        for seed in (0, 1):
            for episode in range(4):
                clip = (42 + seed + episode) % 4
                rows.append({"preset": preset, "train_seed": seed, "env_seed": 42 + seed, "mode": "video_hard",
                             "episode": episode, "return": (100 if clip < 2 else 300) - minus,
                             "clip": clip if with_clip else "", "checkpoint": f"{preset}-s{seed}.pt"})
            rows.append({**rows[-1], "mode": "train", "return": 999})  # another mode: not read
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return path


def test_subsets_and_pairs(tmp_path):
    lines = MAIN([str(_episodes(tmp_path / "e.csv", True)), "--subsets", "0-1,2-3,0-3", "--reps", "200",
                  "--out", str(tmp_path / "clips.md")])
    assert "video_hard: 16 episodes over clips 0-3 (4 distinct)." in lines[2]
    assert "| a | 100 ± 0 (2 seeds) | 300 ± 0 (2 seeds) | 200 ± 0 (2 seeds) |" in lines
    assert "| b | 90 ± 0 (2 seeds) | 290 ± 0 (2 seeds) | 190 ± 0 (2 seeds) |" in lines
    assert "| a - b | 4 | 8 | +10 | [+10, +10] | 4 of 4 | s0 +10, s1 +10 |" in lines
    assert (tmp_path / "clips.md").read_text().splitlines() == lines


def test_files_without_a_clip_column_need_the_folder_size(tmp_path):
    path = _episodes(tmp_path / "e.csv", False)
    with pytest.raises(ValueError, match="--clips-from-seed"):
        MAIN([str(path)])
    assert "| a | 100 ± 0 (2 seeds) | 300 ± 0 (2 seeds) |" in MAIN([str(path), "--clips-from-seed", "4",
                                                                  "--subsets", "0-1,2-3", "--reps", "50"])
    with pytest.raises(ValueError, match="ranges like"):
        MAIN([str(path), "--clips-from-seed", "4", "--subsets", "low-high"])


def test_labels_name_each_files_rows_and_seed_keeps_one(tmp_path):
    one, two = _episodes(tmp_path / "one.csv", True), _episodes(tmp_path / "two.csv", True)
    lines = MAIN([str(one), str(two), "--labels", "x,y", "--seed", "1", "--subsets", "0-3", "--reps", "50"])
    assert "video_hard: 16 episodes over clips 0-3 (4 distinct)." in lines[2]  # 2 files x 2 presets x 4, seed 1
    assert "| x/a | 200 (1 seed) |" in lines and "| x/a - y/a | 4 | 4 | +0 | [+0, +0] | 0 of 4 | s1 +0 |" in lines
    with pytest.raises(ValueError, match="names 1 files"):
        MAIN([str(one), str(two), "--labels", "x"])


def test_each_seeds_difference_is_shown_beside_the_pooled_one(tmp_path):
    path = _episodes(tmp_path / "e.csv", True)
    with path.open() as f:
        rows = list(csv.DictReader(f))
    for r in rows:  # b: 10 below a on seed 0, 30 above it on seed 1
        if r["preset"] == "b" and r["train_seed"] == "1":
            r["return"] = float(r["return"]) + 40
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = MAIN([str(path), "--subsets", "0-3", "--reps", "50"])
    assert "| a - b | 4 | 8 | -10 | [-10, -10] | 0 of 4 | s0 +10, s1 -30 |" in lines
