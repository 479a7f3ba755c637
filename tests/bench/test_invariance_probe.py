"""bench/invariance_probe.py: several rollouts per policy read as mean ± std, every rollout kept."""

import pytest

from bench.invariance_probe import cell, main, over_rollouts


def test_rollouts_are_averaged_and_their_spread_kept():
    row = over_rollouts([{"ratio_video_hard": 0.2, "action_gap_video_hard": 0.1},
                         {"ratio_video_hard": 0.6, "action_gap_video_hard": 0.3}])
    assert row == pytest.approx({"ratio_video_hard": 0.4, "ratio_video_hard_std": 0.2,
                                 "action_gap_video_hard": 0.2, "action_gap_video_hard_std": 0.1})
    assert cell(row, "video_hard", spread=True) == "0.40 ± 0.20 (0.20)"
    assert cell(row, "video_hard", spread=False) == "0.40 (0.20)"


def test_rollouts_must_be_positive(capsys):
    with pytest.raises(SystemExit):
        main(["policy.pt", "--rollouts", "0"])
    assert "--rollouts must be >= 1, got 0" in capsys.readouterr().err
