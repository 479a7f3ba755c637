"""bench/invariance_probe.py: several rollouts per policy read as mean ± std, every rollout kept."""

import json
from pathlib import Path

import pytest

from bench.invariance_probe import cell, main, over_rollouts, paired_lines


def test_rollouts_are_averaged_and_their_spread_kept():
    row = over_rollouts([{"ratio_video_hard": 0.2, "action_gap_video_hard": 0.1},
                         {"ratio_video_hard": 0.6, "action_gap_video_hard": 0.3}])
    assert row == pytest.approx({"ratio_video_hard": 0.4, "ratio_video_hard_std": 0.2,
                                 "action_gap_video_hard": 0.2, "action_gap_video_hard_std": 0.1})
    assert cell(row, "video_hard", spread=True) == "0.40 ± 0.20 (0.20)"
    assert cell(row, "video_hard", spread=False) == "0.40 (0.20)"


def test_rollouts_and_labels_are_checked(capsys):
    with pytest.raises(SystemExit):
        main(["policy.pt", "--rollouts", "0"])
    assert "--rollouts must be >= 1, got 0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["a.pt", "b.pt", "--labels", "x"])
    assert "--labels names 1 policies, got 2" in capsys.readouterr().err


def test_presets_are_paired_on_shared_env_seeds_only():
    def row(preset, seed, env_seeds, ratios):
        return {"preset": preset, "seed": seed, "env_seeds": env_seeds,
                "rollouts": [{"ratio_video_hard": x, "action_gap_video_hard": x / 2} for x in ratios]}

    rows = [row("pqda", 0, [42, 43], [0.6, 0.8]), row("svea", 0, [42, 43], [0.5, 0.5]),
            row("pqda", 1, [43, 44], [0.9, 0.9]), row("svea", 1, [99, 100], [0.1, 0.1])]  # seed 1: other clips
    lines = paired_lines(rows, ["video_hard"], reps=200)
    assert lines[2] == ("| pqda - svea | ratio_video_hard | 2 | +0.20 | [+0.10, +0.30] | 0 of 2 | s0 +0.20, "
                        "s1 not paired (other env seeds) |")
    assert lines[3].startswith("| pqda - svea | action_gap_video_hard | 2 | +0.10 |")
    assert paired_lines(rows[:1], ["video_hard"]) == []  # one preset: nothing to pair


def test_two_policies_of_one_preset_and_seed_need_labels(capsys):
    policy = str(Path(__file__).resolve().parents[2] / "results" / "policies" / "cartpole-swingup" / "sac-s0.pt")
    with pytest.raises(SystemExit):
        main([policy, policy, "--looks", "", "--steps", "2"])
    assert "several policies are sac-s0 (preset and seed): name each with --labels" in capsys.readouterr().err


def test_tables_from_an_earlier_json_need_no_policies_and_keep_its_figures(tmp_path, capsys):
    saved = {"command": "python -m bench.invariance_probe a.pt --rollouts 2", "root": "data", "looks": ["video_hard"],
             "steps": 5, "rollouts": 2, "versions": {"torch": "old"},
             "rows": [{"preset": "pqda", "seed": 1, "env_seeds": [8, 9], "ratio_video_hard": 0.5,
                       "ratio_video_hard_std": 0.1, "action_gap_video_hard": 0.2,
                       "rollouts": [{"ratio_video_hard": 0.4, "action_gap_video_hard": 0.2}] * 2}]}
    source = tmp_path / "earlier.json"
    source.write_text(json.dumps(saved))
    main(["--tables-from", str(source), "--out", str(tmp_path), "--name", "again"])
    text = (tmp_path / "again.md").read_text()
    assert "mean ± std over 2 rollouts (env seeds seed + 7 onwards)" in text  # the offset read from the rows
    assert "| pqda-s1 | 0.50 ± 0.10 (0.20) |" in text
    assert "    python -m bench.invariance_probe a.pt --rollouts 2\n" in text  # the command that probed
    assert not (tmp_path / "again.json").exists()
    with pytest.raises(SystemExit):
        main(["a.pt", "--tables-from", str(source)])
    assert "give policies to probe or --tables-from JSON (an earlier run's), one of the two" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([])
    assert "one of the two" in capsys.readouterr().err


def test_precision_overrides_the_policys_own(tmp_path):
    policy = str(Path(__file__).resolve().parents[2] / "results" / "policies" / "cartpole-swingup" / "sac-s0.pt")
    read = {}
    for precision in ("fp32", "bf16"):
        main([policy, "--looks", "", "--steps", "3", "--precision", precision, "--out", str(tmp_path), "--name", precision])
        read[precision] = json.loads((tmp_path / f"{precision}.json").read_text())["rows"][0]["rollouts"][0]
    assert read["fp32"].keys() == read["bf16"].keys() == {"ratio_still", "action_gap_still", "ratio_moving",
                                                           "action_gap_moving"}
    assert read["fp32"] != read["bf16"]  # the same states, computed in another precision
