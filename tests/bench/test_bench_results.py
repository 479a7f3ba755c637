"""bench/_timing.py's write_results: every bench's JSON names the versions its figures came from."""

import importlib
import json
from pathlib import Path

import torch

BENCH = Path(__file__).parents[2] / "bench"


def test_results_record_the_versions_that_made_them(monkeypatch, tmp_path, capsys):
    monkeypatch.syspath_prepend(str(BENCH))
    timing = importlib.import_module("_timing")
    timing.write_results(tmp_path / "speed", {"ms": 1.5}, ["| ms |", "| 1.5 |"])
    result = json.loads((tmp_path / "speed.json").read_text())
    assert result["ms"] == 1.5 and result["versions"]["torch"] == torch.__version__
    assert {"python", "numpy", "mujoco"} <= set(result["versions"])
    assert (tmp_path / "speed.md").read_text() == "| ms |\n| 1.5 |\n" and "| 1.5 |" in capsys.readouterr().out
