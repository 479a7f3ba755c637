"""recipes/probe_curves.py: returns and probe ratios of runs at chosen frames, one markdown row each."""

import runpy
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _run(root: Path, name: str, points: dict[str, list[tuple[int, float]]]) -> Path:
    run = root / name / "pqda-s0"
    for key, rows in points.items():
        group, scalar = key.split("/")
        path = run / "scalars" / group / f"{scalar}.csv"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("".join(f"{f},{v}\n" for f, v in rows))
    return run


def test_rows_per_run_and_frame_with_missing_values_dashed(tmp_path):
    a = _run(tmp_path, "per_frame", {"eval/return_train": [(4000, 100.4), (8000, 150.6)],
                                     "probe/ratio_moving": [(4000, 0.812), (8000, 0.5)],
                                     "probe/action_gap_moving": [(4000, 0.3333)]})
    b = _run(tmp_path, "static", {"eval/return_train": [(4000, 90.0)]})
    main = runpy.run_path(str(ROOT / "recipes" / "probe_curves.py"))["main"]
    lines = main([str(a), str(b), "--frames", "4000,8000,12000", "--out", str(tmp_path)])
    assert lines[0].startswith("`python recipes/probe_curves.py ") and lines[1] == ""
    assert lines[2] == "| run | frames | return_train | ratio_moving | action_gap_moving |"
    assert "| per_frame/pqda-s0 | 4000 | 100 | 0.81 | 0.33 |" in lines
    assert "| per_frame/pqda-s0 | 8000 | 151 | 0.50 | - |" in lines
    assert "| static/pqda-s0 | 4000 | 90 | - | - |" in lines
    assert not any("| 12000 |" in line for line in lines)
    assert (tmp_path / "probe.md").read_text().splitlines() == lines


def test_a_final_evaluation_gets_its_own_rows(tmp_path):
    run = _run(tmp_path, "static", {"eval/return_train": [(4000, 90.0)]})
    (run / "final").mkdir()
    rows = [f"{m},{e},{r},{c}" for m, returns in (("train", [100, 200]), ("video_hard", [50, 50, 80]))
            for e, (r, c) in enumerate(zip(returns, [3, 4, 5] if m == "video_hard" else ["", ""]))]
    (run / "final" / "episodes.csv").write_text("mode,episode,return,clip\n" + "\n".join(rows) + "\n")
    main = runpy.run_path(str(ROOT / "recipes" / "probe_curves.py"))["main"]
    lines = main([str(run), "--frames", "4000"])
    assert "| static/pqda-s0 | train | 2 | - | 150 ± 50 | [100, 200] |" in lines
    assert "| static/pqda-s0 | video_hard | 3 | 3 | 60 ± 14 | [50, 80] |" in lines


def test_the_q_gaps_are_averaged_over_each_window_and_svea_shows_dashes(tmp_path):
    pqda = _run(tmp_path, "static", {"train/q_gap": [(800, 1.0), (1600, 3.0), (4800, 5.0)],
                                     "train/q_gap_view": [(800, 0.5), (1600, 2.5), (4800, 4.0)],
                                     "train/q_gap_action": [(800, 0.1), (1600, 0.3), (4800, 0.2)],
                                     "train/q_mean": [(800, 10.0), (1600, 20.0), (4800, 40.0)]})
    svea = _run(tmp_path, "svea_static", {"train/q_gap": [(800, 0.25)], "train/q_mean": [(800, 8.0)]})
    sac = _run(tmp_path, "sac", {"train/q_mean": [(800, 9.0)]})
    main = runpy.run_path(str(ROOT / "recipes" / "probe_curves.py"))["main"]
    lines = main([str(pqda), str(svea), str(sac), "--frames", "8000,4000"])
    head = lines.index("| run | frames | q_mean | q_gap | q_gap_view | q_gap_action |")
    assert lines[head + 2:] == ["| static/pqda-s0 | 0-4000 | 15.00 | 2.00 | 1.50 | 0.20 |",
                                "| static/pqda-s0 | 4000-8000 | 40.00 | 5.00 | 4.00 | 0.20 |",
                                "| svea_static/pqda-s0 | 0-4000 | 8.00 | 0.25 | - | - |"]
