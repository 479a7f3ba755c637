"""bench/_timing.py's write_results: every bench's JSON names the versions its figures came from."""

import importlib
import json
from pathlib import Path

import torch

ROOT = Path(__file__).parents[2]


def test_results_record_the_versions_that_made_them(monkeypatch, tmp_path, capsys):
    monkeypatch.syspath_prepend(str(ROOT))
    timing = importlib.import_module("bench._timing")
    timing.write_results(tmp_path / "speed", {"ms": 1.5}, ["| ms |", "| 1.5 |"])
    result = json.loads((tmp_path / "speed.json").read_text())
    assert result["ms"] == 1.5 and result["versions"]["torch"] == torch.__version__
    assert {"python", "numpy", "mujoco"} <= set(result["versions"])
    assert (tmp_path / "speed.md").read_text() == "| ms |\n| 1.5 |\n" and "| 1.5 |" in capsys.readouterr().out


def test_results_record_the_command_as_a_user_types_it_not_a_path_of_this_machine(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))
    timing = importlib.import_module("bench._timing")
    monkeypatch.delenv("MALLOC_MMAP_THRESHOLD_", raising=False)
    main = type("Main", (), {"__spec__": type("Spec", (), {"name": "bench.augment_speed"})()})()
    monkeypatch.setitem(__import__("sys").modules, "__main__", main)  # as `python -m bench.augment_speed` sets it
    monkeypatch.setattr("sys.argv", [str(ROOT / "bench" / "augment_speed.py"), "--reps", "6", "--out", "a b"])
    assert timing.bench_command() == "python -m bench.augment_speed --reps 6 --out 'a b'"
    monkeypatch.setenv("MALLOC_MMAP_THRESHOLD_", "4000000000")
    assert timing.bench_command(["--reps", "1"]) == "MALLOC_MMAP_THRESHOLD_=4000000000 python -m bench.augment_speed --reps 1"
