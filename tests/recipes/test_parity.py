"""recipes/parity.py: two settings' runs, same presets and seeds, final returns against the seed spread."""

import csv
import runpy
from pathlib import Path

import pytest

MAIN = runpy.run_path(str(Path(__file__).parents[2] / "recipes" / "parity.py"))["main"]


def _run(root: Path, preset: str, seed: int, precision: str | None, returns: list[float], q_gap=None,
         every: int = 4000) -> None:
    run_dir = root / f"{preset}-s{seed}"
    (run_dir / "hydra" / ".hydra").mkdir(parents=True)
    (run_dir / "hydra" / ".hydra" / "config.yaml").write_text(
        f"seed: {seed}\nalgo:\n  name: {preset}\nenv:\n  task: cartpole-swingup\n"
        + ("" if precision is None else f"precision: {precision}\n"))
    (run_dir / "scalars" / "eval").mkdir(parents=True)
    (run_dir / "scalars" / "eval" / "return_train.csv").write_text(
        "".join(f"{every * (i + 1)},{r}\n" for i, r in enumerate(returns)))
    if q_gap is not None:
        (run_dir / "scalars" / "train").mkdir(parents=True)
        (run_dir / "scalars" / "train" / "q_gap.csv").write_text("".join(f"{f},{v}\n" for f, v in q_gap))
        (run_dir / "scalars" / "train" / "q_mean.csv").write_text("".join(f"{f},{10 * v}\n" for f, v in q_gap))


def test_final_returns_within_and_beyond_the_seed_spread(tmp_path):
    bf16, fp32 = tmp_path / "study", tmp_path / "fp32"
    # bf16 ran longer (12k frames) and a third seed: cut at 8k, seeds 0 and 1 only
    _run(bf16, "sac", 0, "auto", [100, 200, 900])
    _run(bf16, "sac", 1, "auto", [120, 260, 900])
    _run(bf16, "sac", 2, "auto", [0, 0, 0])
    _run(fp32, "sac", 0, "fp32", [110, 230])
    _run(fp32, "sac", 1, "fp32", [90, 250])  # finals 260, 200 vs 230, 250: gap -10, ranges 60, 20
    _run(bf16, "pqda", 0, "auto", [50, 100], q_gap=[(1000, 0.1), (5000, 0.1), (9000, 5.0)])
    _run(bf16, "pqda", 1, "auto", [60, 110], q_gap=[(1000, 0.1), (5000, 0.3)])
    _run(fp32, "pqda", 0, None, [40, 300], q_gap=[(1000, 0.5), (5000, 0.5)])  # no precision field: fp32
    _run(fp32, "pqda", 1, None, [70, 320], q_gap=[(1000, 0.6), (5000, 0.6)])
    out = tmp_path / "out"
    result = MAIN([str(bf16), str(fp32), "--frames", "8000", "--out", str(out)])
    assert result["sac"]["seeds"] == [0, 1]
    assert result["sac"]["final"] == pytest.approx(
        {"mean_auto": 230.0, "mean_fp32": 240.0, "gap": 10.0, "spread": 60.0, "beyond": False})
    assert result["pqda"]["final"]["gap"] == pytest.approx(205.0) and result["pqda"]["final"]["beyond"]
    # q_gap means up to 8k frames (the 9k point is cut): 0.1 and 0.2 vs 0.5 and 0.6
    assert result["pqda"]["q_gap"] == pytest.approx(
        {"mean_auto": 0.15, "mean_fp32": 0.55, "gap": 0.4, "spread": 0.1, "beyond": True})
    assert result["pqda"]["q_mean"]["gap"] == pytest.approx(4.0)  # written as 10 x q_gap
    assert "q_gap" not in result["sac"] and "q_mean" not in result["sac"]
    md = (out / "parity.md").read_text()
    assert "sac, final return at 8000 frames: fp32 240 vs auto 230 (gap +10), seed spread 60: within" in md
    assert "pqda, final return at 8000 frames: fp32 310 vs auto 105 (gap +205), seed spread 20: **differ beyond" in md
    assert "| 8000 | 200.0 | 260.0 | 230.0 | 250.0 |" in md
    with (out / "parity.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 2 * 2 * 2 and {r["side"] for r in rows} == {"auto", "fp32"}
    assert max(int(r["frames"]) for r in rows) == 8000
    assert (out / "parity.png").stat().st_size > 0


def test_a_run_short_of_the_frames_is_refused_naming_it(tmp_path):
    _run(tmp_path / "a", "sac", 0, "bf16", [1, 2, 3])
    _run(tmp_path / "b", "sac", 0, "fp32", [1, 2])
    with pytest.raises(ValueError, match=r"sac-s0' has no eval at 12000 frames \(its last at or before: 8000\)"):
        MAIN([str(tmp_path / "a"), str(tmp_path / "b"), "--frames", "12000", "--presets", "sac",
              "--out", str(tmp_path / "out")])


def test_no_common_seed_or_one_setting_on_both_sides_is_refused(tmp_path):
    _run(tmp_path / "a", "sac", 0, "bf16", [1, 2])
    _run(tmp_path / "b", "sac", 1, "fp32", [1, 2])
    _run(tmp_path / "c", "sac", 0, "bf16", [1, 2])
    common = [str(tmp_path / "a"), str(tmp_path / "b"), "--frames", "8000", "--presets", "sac", "--out", str(tmp_path)]
    with pytest.raises(ValueError, match="preset 'sac': no seed that both"):
        MAIN(common)
    with pytest.raises(ValueError, match="both sides are 'bf16'"):
        MAIN([str(tmp_path / "a"), str(tmp_path / "c"), *common[2:]])


def test_one_seed_a_side_gets_no_verdict(tmp_path):
    bf16, fp32 = tmp_path / "study", tmp_path / "fp32"
    _run(bf16, "pqda", 0, "auto", [100, 300])
    _run(bf16, "pqda", 1, "auto", [100, 200])
    _run(fp32, "pqda", 0, "fp32", [100, 180])  # seed 1's fp32 run is not there yet
    result = MAIN([str(bf16), str(fp32), "--frames", "8000", "--presets", "pqda", "--out", str(tmp_path / "out")])
    assert result["pqda"]["seeds"] == [0] and result["pqda"]["final"]["beyond"] is None
    assert "seed spread 0: one seed on a side" in (tmp_path / "out" / "parity.md").read_text()
