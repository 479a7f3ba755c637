"""recipes/compare_runs.py: every scalar of a few runs side by side, by the frames each was logged at."""

import runpy
from pathlib import Path

import pytest

MAIN = runpy.run_path(str(Path(__file__).parents[2] / "recipes" / "compare_runs.py"))["main"]


def _run(root: Path, preset: str, scalars: dict[str, list[tuple[int, float]]]) -> str:
    run_dir = root / preset
    (run_dir / "hydra" / ".hydra").mkdir(parents=True)
    (run_dir / "hydra" / ".hydra" / "config.yaml").write_text(
        f"seed: 0\nalgo:\n  name: {preset}\nenv:\n  task: cartpole-swingup\n")
    for name, points in scalars.items():
        path = run_dir / "scalars" / f"{name}.csv"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("".join(f"{f},{v}\n" for f, v in points))
    return str(run_dir)


def test_tables_by_frames_and_files(tmp_path):
    a = _run(tmp_path, "pqda-fp32", {"eval/return_train": [(2000, 10.0), (4000, 30.0)],
                                     "train/loss_qvalue": [(1800, 2.5)]})
    b = _run(tmp_path, "pqda-bf16", {"eval/return_train": [(2000, 12.0)], "train/loss_qvalue": [(1800, 2.4)]})
    out = tmp_path / "out"
    runs = MAIN([a, b, "--out", str(out)])
    assert list(runs) == ["pqda-fp32 s0", "pqda-bf16 s0"]
    md = (out / "compare.md").read_text()
    assert "| 2000 | 10 | 12 |" in md and "| 4000 | 30 |  |" in md and "| 1800 | 2.5 | 2.4 |" in md
    assert md.index("eval/return_train") < md.index("train/loss_qvalue")  # eval first
    assert len((out / "compare.csv").read_text().splitlines()) == 1 + 5
    assert (out / "compare.png").stat().st_size > 0


def test_two_runs_with_one_name_are_refused(tmp_path):
    a = _run(tmp_path / "x", "pqda", {"train/alpha": [(1, 0.1)]})
    b = _run(tmp_path / "y", "pqda", {"train/alpha": [(1, 0.1)]})
    with pytest.raises(ValueError, match="distinct presets"):
        MAIN([a, b, "--out", str(tmp_path / "out")])
