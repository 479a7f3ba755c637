"""Aggregation over seeds: rliable's IQM and stratified bootstrap, DMC-GB's per-seed means, the sweep recipe."""

from __future__ import annotations

import csv
import json
import runpy
from pathlib import Path

import numpy as np
import pytest

from torchrl_pqda.evaluation.aggregate import (
    iqm,
    markdown_table,
    seed_scores,
    stratified_bootstrap_ci,
    summarise,
)
from torchrl_pqda.runner.run_logs import read_episodes, read_run_info

ROOT = Path(__file__).resolve().parents[2]
RLIABLE = ROOT / "results" / "aggregate" / "rliable_agreement.json"


def test_iqm_is_rliables_trimmed_mean():
    # rliable's tests/rliable/metrics_test.py
    assert iqm([[1, 2], [2, 2], [1, 1], [2, 1]]) == 1.5
    assert iqm([[1, 1], [2, 2], [3, 3]]) == 2
    scipy_stats = pytest.importorskip("scipy.stats")  # rliable's aggregate_iqm is scipy's trim_mean(0.25)
    rng = np.random.default_rng(0)
    for n in (1, 2, 3, 4, 5, 7, 8, 13, 50):
        x = rng.lognormal(5, 1, size=n)
        assert iqm(x) == pytest.approx(scipy_stats.trim_mean(x, 0.25))
    rows = rng.normal(size=(6, 9))
    np.testing.assert_allclose(iqm(rows, axis=-1), [scipy_stats.trim_mean(r, 0.25) for r in rows])
    with pytest.raises(ValueError, match="empty"):
        iqm([])


@pytest.mark.parametrize("case", ["library_test_x_5x16", "metrics_test_y_3x2", "returns_5x3", "returns_3x1",
                                  "returns_10x5_outlier"])
def test_interval_matches_rliable(case):
    """rliable's own numbers (bench/rliable_agreement.py, 50000 replicates); ours differ by Monte Carlo error."""
    ref = json.loads(RLIABLE.read_text())["cases"][case]
    scores = np.array(ref["scores"])
    assert iqm(scores) == pytest.approx(ref["rliable"]["iqm"], abs=1e-9)
    lo, hi = stratified_bootstrap_ci(scores, reps=20_000, seed=1)
    (ref_lo, ref_hi), width = ref["rliable"]["ci"], ref["rliable"]["ci"][1] - ref["rliable"]["ci"][0]
    assert lo == pytest.approx(ref_lo, abs=0.03 * width) and hi == pytest.approx(ref_hi, abs=0.03 * width)
    assert lo < iqm(scores) < hi  # rliable's library_test: the point estimate lies inside


def test_bootstrap_resamples_runs_within_each_task():
    # task 0 always scores 0 and task 1 always 100: a stratified replicate keeps 4 of each, so IQM = 50 always;
    # resampling the 8 pooled runs freely would not
    scores = np.array([[0.0, 100.0]] * 4)
    assert stratified_bootstrap_ci(scores, reps=2000) == (50.0, 50.0)
    # ragged tasks (a missing seed) are allowed; seeds make the interval reproducible
    ragged = [[10.0, 20.0, 30.0], [200.0, 400.0]]
    assert stratified_bootstrap_ci(ragged, reps=500, seed=3) == stratified_bootstrap_ci(ragged, reps=500, seed=3)
    with pytest.raises(ValueError, match="at least one run"):
        stratified_bootstrap_ci([[1.0], []])
    with pytest.raises(ValueError, match="size"):
        stratified_bootstrap_ci([1.0, 2.0], size=95)


def test_per_seed_mean_first_then_over_seeds():
    recs = [{"task": "t", "mode": "video_hard", "preset": "pqda", "train_seed": s, "return": r}
            for s, r in [(0, 100.0), (0, 300.0), (1, 400.0), (2, 600.0)]]
    scores = seed_scores(recs)
    assert [(s["seed"], s["score"], s["episodes"]) for s in scores] == [(0, 200.0, 2), (1, 400.0, 1), (2, 600.0, 1)]
    (row,) = summarise(scores, reps=1000)
    # DMC-GB: mean of the per-seed means (400), not of the 4 episodes (350); population std over seeds
    assert row["mean"] == 400.0 and row["std"] == pytest.approx(np.std([200.0, 400.0, 600.0]))
    assert (row["seeds"], row["episodes"]) == (3, 4)
    assert row["ci_low"] <= row["iqm"] <= row["ci_high"]
    assert "400 ± 163" in markdown_table([row])
    with pytest.raises(KeyError, match="preset"):
        seed_scores([{"task": "t", "mode": "m", "train_seed": 0, "return": 1.0}])


def test_over_tasks_the_strata_are_tasks():
    scores = [{"task": t, "mode": "train", "preset": "p", "seed": s, "score": v}
              for t, vals in (("a", [0.0, 0.0]), ("b", [100.0, 100.0])) for s, v in enumerate(vals)]
    (row,) = summarise(scores, ("mode", "preset"), strata="task", reps=500)
    assert (row["mean"], row["iqm"], row["ci_low"], row["ci_high"], row["seeds"]) == (50.0, 50.0, 50.0, 50.0, 4)
    assert np.isnan(row["std"])


def _write_run(root: Path, preset: str, seed: int, curves: dict[str, list[tuple[int, float]]]) -> Path:
    run_dir = root / f"{preset}-cartpole-swingup-s{seed}"
    (run_dir / "hydra" / ".hydra").mkdir(parents=True)
    # as hydra saves it: unresolved interpolations; odd seeds as runs from before the schema saved theirs
    (run_dir / "hydra" / ".hydra" / "config.yaml").write_text(
        f"task:\n  name: cartpole-swingup\nalgo:\n  name: {preset}\nseed: {seed}\nenv:\n  task: ${{task.name}}\n"
        if seed % 2 else
        f"preset: {preset}\nseed: {seed}\nrun_dir: runs/${{preset}}-${{env.task}}-s${{seed}}\nenv:\n  task: cartpole-swingup\n")
    (run_dir / "scalars" / "eval").mkdir(parents=True)
    for mode, points in curves.items():
        (run_dir / "scalars" / "eval" / f"return_{mode}.csv").write_text("".join(f"{f},{r}\n" for f, r in points))
    return run_dir


def test_recipe_tables_and_band_plot_from_logs(tmp_path):
    sweep = tmp_path / "sweep"
    for preset, base in (("sac", 100.0), ("pqda", 200.0)):
        for seed in (0, 1):
            _write_run(sweep, preset, seed, {
                "train": [(100, base + 10 * seed), (200, base + 50 + 10 * seed)],
                "video_hard": [(100, base / 2 + 2 * seed), (200, base / 2 + 20 + 2 * seed)],
            })
    assert read_run_info(sweep / "sac-cartpole-swingup-s1") == {
        "run": str(sweep / "sac-cartpole-swingup-s1"), "preset": "sac", "task": "cartpole-swingup", "seed": 1}
    episodes = tmp_path / "eval" / "episodes.csv"
    episodes.parent.mkdir()
    with episodes.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["checkpoint", "preset", "task", "train_seed", "env_seed", "mode", "episode", "return", "length"])
        for seed, returns in ((0, [300.0, 500.0]), (1, [600.0, 600.0])):
            w.writerows([f"s{seed}.pt", "pqda", "cartpole-swingup", seed, seed + 42, "video_hard", e, r, 125]
                        for e, r in enumerate(returns))
    main = runpy.run_path(str(ROOT / "recipes" / "aggregate.py"))["main"]
    out = tmp_path / "agg"
    result = main([str(sweep), str(episodes), "--out", str(out), "--reps", "2000", "--curve-reps", "200"])

    final = {(r["source"], r["preset"], r["mode"]): r for r in result["final"]}
    # episodes: per-seed means 400 and 600 -> 500 ± 100
    assert (final["episodes", "pqda", "video_hard"]["mean"], final["episodes", "pqda", "video_hard"]["std"]) == (
        500.0, 100.0)
    # last logged eval (200 frames): sac train seeds 150, 160
    assert final["last_eval", "sac", "train"]["mean"] == 155.0 and final["last_eval", "sac", "train"]["seeds"] == 2
    curves = {(c["preset"], c["mode"], c["frames"]): c for c in result["curves"]}
    assert curves["pqda", "train", 100]["mean"] == 205.0 and curves["pqda", "train", 100]["std"] == 5.0
    summary = (out / "summary.md").read_text()
    assert "| cartpole-swingup | pqda | 500 ± 100 |" in summary  # the episodes table
    assert "| cartpole-swingup | sac | 155 ± 5 | 71 ± 1 |" in summary  # the last-eval table: train, video_hard
    assert "recipes/aggregate.py" in summary.splitlines()[0]
    assert (out / "curves.png").stat().st_size > 10_000
    with (out / "curves.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 2 * 2 * 2  # presets x modes x frame counts
    with (out / "runs.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 2 * 2 * 2 * 2  # + seeds

    _write_run(tmp_path / "again", "sac", 1, {"train": [(100, 1.0)]})
    with pytest.raises(ValueError, match="both task, preset, seed"):
        main([str(sweep), str(tmp_path / "again"), "--out", str(out)])


def test_episode_files_without_a_preset_need_one(tmp_path):
    path = tmp_path / "episodes.csv"
    path.write_text("checkpoint,task,train_seed,env_seed,mode,episode,return,length\nc.pt,t,0,42,train,0,5.0,3\n")
    with pytest.raises(ValueError, match="--preset"):
        read_episodes(path)
    (rec,) = read_episodes(path, preset="sac")
    assert (rec["preset"], rec["train_seed"], rec["return"], rec["length"]) == ("sac", 0, 5.0, 3)


def test_a_row_of_one_seed_says_so_instead_of_a_spread():
    """A method trained once beside three-seed rows: its row says one seed, no ``± 0``, no ``[x, x]`` interval."""
    scores = [{"task": "t", "mode": "train", "preset": p, "seed": s, "score": v}
              for p, vals in (("pqda", [100.0, 200.0, 300.0]), ("soda", [250.0])) for s, v in enumerate(vals)]
    rows = summarise(scores, reps=500)
    assert markdown_table(rows).splitlines()[2:] == ["| t | pqda | 200 ± 82 |", "| t | soda | 250 (1 seed) |"]
    assert markdown_table(rows, "iqm").splitlines()[-1] == "| t | soda | 250 (1 seed) |"


def _write_episodes(path: Path, rows: list[tuple]) -> Path:
    """rows: (checkpoint, train_seed, mode, [returns]); the clip set in video_source, as eval_cvdmc writes it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["checkpoint", "preset", "task", "train_seed", "env_seed", "mode", "episode", "return", "length",
                    "video_source"])
        for ckpt, seed, mode, returns, source in rows:
            w.writerows([ckpt, "pqda", "t", seed, seed + 42, mode, e, r, 125, source] for e, r in enumerate(returns))
    return path


def test_later_wins_takes_a_re_evaluated_mode_from_the_last_path(tmp_path):
    """The study's video_hard over 5 clips, re-evaluated over 50: refused as a mix, taken from the later file with
    ``--later-wins`` (train stays the first file's), and the replacement is written down."""
    old = _write_episodes(tmp_path / "eval" / "episodes.csv", [
        ("s0.pt", 0, "train", [300.0, 300.0], ""), ("s0.pt", 0, "video_hard", [280.0, 290.0], "5 videos"),
        ("s0.pt", 0, "video_easy", [310.0, 310.0], "2 videos")])
    new = _write_episodes(tmp_path / "vh50" / "episodes.csv", [("s0.pt", 0, "video_hard", [180.0, 200.0], "50 videos")])
    main = runpy.run_path(str(ROOT / "recipes" / "aggregate.py"))["main"]
    with pytest.raises(ValueError, match="video_hard"):  # two clip sets in one mean
        main([str(old), str(new), "--out", str(tmp_path / "mixed"), "--reps", "100"])
    result = main([str(old), str(new), "--later-wins", "--out", str(tmp_path / "agg"), "--reps", "100"])
    means = {r["mode"]: (r["mean"], r["episodes"]) for r in result["final"]}
    assert means == {"train": (300.0, 2), "video_hard": (190.0, 2), "video_easy": (310.0, 2)}
    summary = (tmp_path / "agg" / "summary.md").read_text()
    assert "| task | preset | train | video_easy | video_hard |" in summary  # the looks' order, whatever the files'
    assert f"- video_hard: {old} replaced by {new}" in summary
    result = main([str(new), str(old), "--later-wins", "--out", str(tmp_path / "agg2"), "--reps", "100"])
    assert {r["mode"]: r["mean"] for r in result["final"]}["video_hard"] == 285.0  # the order given decides
    assert "| task | preset | train | video_easy | video_hard |" in (tmp_path / "agg2" / "summary.md").read_text()
