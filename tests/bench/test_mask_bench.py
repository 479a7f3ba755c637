"""bench/mask_quality.py: a task's streams are the same whichever --tasks picks, so a subset reproduces the full run."""

import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]


@pytest.fixture
def mask_quality(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the benches are the package bench/, run from the repository root
    return importlib.import_module("bench.mask_quality")


class Recorded(Exception):
    pass


def test_a_task_alone_gets_the_seeds_it_gets_in_the_full_run(mask_quality, monkeypatch, tmp_path):
    seeds = []

    def stream(cache, setting, task, seed, *args):  # stands in for rendering: notes the seed, then stops
        seeds.append((setting, task, seed))
        raise Recorded

    monkeypatch.setattr(mask_quality, "stream", stream)
    args = ["--methods", "colour_change", "--seeds", "1", "--out", str(tmp_path)]
    for tasks in ("finger-spin", "walker-walk"):
        with pytest.raises(Recorded):
            mask_quality.main([*args, "--settings", "ar1", "--tasks", tasks])
    index = mask_quality.DMC.index
    assert seeds == [("ar1", "finger-spin", mask_quality.stream_seed(0, index("finger-spin"))),
                     ("ar1", "walker-walk", mask_quality.stream_seed(0, index("walker-walk")))]
    with pytest.raises(SystemExit, match="robot-reach"):  # a task of another setting, not silently skipped
        mask_quality.main([*args, "--settings", "dmcgb", "--tasks", "robot-reach"])
