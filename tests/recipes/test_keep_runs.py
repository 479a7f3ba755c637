"""recipes/keep_runs.py: a finished run's config, scalars and log, without its progress bars, read back as a run."""

import json
import runpy
from pathlib import Path

import pytest

from torchrl_pqda.runner.run_logs import read_eval_points

KEEP = runpy.run_path(str(Path(__file__).parents[2] / "recipes" / "keep_runs.py"))

LOG = ("2026-12-20T13:36:23Z start runs/study/pqda-s1 resume=false\n"
       "precision=auto: the encoder computes in torch.bfloat16 on cpu\n"
       "pqda:   0%|  | 8/100 [00:00<17:28, 95.41frame/s]\rpqda:  50%|  | 50/100 [01:02:03<1:00, 9frame/s]\r"
       "2026-12-20T15:00:00Z stopped (exit 137); run this script again to continue\n"
       "2026-12-20T15:01:00Z start runs/study/pqda-s1 resume=true\n"
       "pqda:  90%|  | 90/100 [00:10<00:01, 9frame/s]\rpqda: 100%|  | 100/100 [00:20<00:00, 9frame/s]\n"
       "2026-12-20T15:02:00Z finished\n")


def make_run(root: Path, name: str = "pqda-s1", finished: bool = True) -> Path:
    run = root / name
    (run / "hydra" / ".hydra").mkdir(parents=True)
    (run / "hydra" / ".hydra" / "config.yaml").write_text(
        "algo:\n  name: pqda\nenv:\n  task: cartpole-swingup\nseed: 1\ncollect:\n  frames: 8000\n")
    for group, scalar, lines in (("eval", "return_train", "4000,100.5\n8000,200.0\n"), ("train", "q_mean", "64,1.5\n")):
        (run / "scalars" / group).mkdir(parents=True)
        (run / "scalars" / group / f"{scalar}.csv").write_text(lines)
    (run / "checkpoint.pt").write_bytes(b"not kept")
    (root / f"{name}.log").write_text(LOG)
    (run / "evaluated.json").write_text(json.dumps({"frames": 8000 if finished else 4000}))  # the recipe's note
    return run


def test_kept_run_reads_back_as_the_run(tmp_path):
    run = make_run(tmp_path / "runs")
    KEEP["main"]([str(run), "--out", str(tmp_path / "kept")])
    kept = tmp_path / "kept" / "pqda-s1"
    assert sorted(str(p.relative_to(kept)) for p in kept.rglob("*") if p.is_file()) == [
        "config.yaml", "scalars/eval/return_train.csv", "scalars/train/q_mean.csv"]  # no checkpoint
    strip = lambda points: [{k: v for k, v in p.items() if k != "run"} for p in points]
    assert strip(read_eval_points([kept])) == strip(read_eval_points([run]))
    assert read_eval_points([kept])[1]["return"] == 200.0
    (kept / "final").mkdir()
    (kept / "final" / "episodes.csv").write_text("mode,return\n")  # eval_cvdmc --out <kept run>/final
    (kept / "scalars" / "train" / "stale.csv").write_text("1,2\n")
    KEEP["main"]([str(run), "--out", str(tmp_path / "kept")])  # kept again: new logs, the final evaluation stays
    assert (kept / "final" / "episodes.csv").is_file() and not (kept / "scalars" / "train" / "stale.csv").exists()


def test_log_keeps_each_segments_last_bar_only():
    lines = KEEP["condense_log"](LOG).splitlines()
    assert [line for line in lines if "frame/s" in line] == [
        "pqda:  50%|  | 50/100 [01:02:03<1:00, 9frame/s]", "pqda: 100%|  | 100/100 [00:20<00:00, 9frame/s]"]
    assert lines[0].endswith("start runs/study/pqda-s1 resume=false") and lines[-1].endswith("finished")
    assert "precision=auto: the encoder computes in torch.bfloat16 on cpu" in lines
    assert lines.index("pqda:  50%|  | 50/100 [01:02:03<1:00, 9frame/s]") == lines.index(
        next(line for line in lines if "stopped" in line)) - 1


def test_unfinished_runs_are_skipped_and_bad_runs_refused(tmp_path):
    runs = tmp_path / "runs"
    done, running = make_run(runs, "sac-s1"), make_run(runs, "svea-s1", finished=False)
    kept = KEEP["main"]([str(done), str(running), "--out", str(tmp_path / "kept"), "--finished-only"])
    assert [p.name for p in kept] == ["sac-s1"] and (tmp_path / "kept" / "sac-s1.log").is_file()
    (done / "hydra" / ".hydra" / "config.yaml").unlink()
    with pytest.raises(FileNotFoundError, match="no saved config"):
        KEEP["main"]([str(done), "--out", str(tmp_path / "kept")])
    with pytest.raises(FileNotFoundError, match="no such run directory"):
        KEEP["main"]([str(runs / "drq-s1"), "--out", str(tmp_path / "kept")])


def test_text_printed_after_a_bar_on_its_line_is_kept():
    log = "sac:  5%|  | 5/100 [00:01<00:19, 5frame/s, eval=nan]Traceback (most recent call last):\nKeyError: 'x'\n"
    assert KEEP["condense_log"](log).splitlines() == [
        "Traceback (most recent call last):", "KeyError: 'x'", "sac:  5%|  | 5/100 [00:01<00:19, 5frame/s, eval=nan]"]


def test_wall_time_sums_segments_and_reads_a_killed_segments_last_bar(tmp_path):
    w = KEEP["wall_time"](KEEP["condense_log"](LOG))
    assert w == {"segments": 2, "seconds": 5017.0 + 60.0, "open_segments": 0, "finished": True}
    killed = "2026-12-20T15:50:00Z start runs/study/svea-s1 resume=false\nsvea:  40%|  | 40/100 [1:02:03<1:00, 9frame/s]\n"
    assert KEEP["wall_time"](killed) == {"segments": 1, "seconds": 3723.0, "open_segments": 1, "finished": False}
    run = make_run(tmp_path / "runs")
    KEEP["main"]([str(run), "--out", str(tmp_path / "kept"), "--walltime", str(tmp_path / "walltime.md")])
    (tmp_path / "kept" / "sac-s0").mkdir()  # kept without a log, as seed 0's rebuilt runs are
    table = KEEP["walltime_table"](tmp_path / "kept").splitlines()
    assert "| pqda-s1 | 2 | 1:24 | True |  |" in table and table[-1].startswith("| sac-s0 | | | | no log kept")
    assert (tmp_path / "walltime.md").read_text().splitlines()[-1] == "| pqda-s1 | 2 | 1:24 | True |  |"


def test_another_run_of_the_same_name_is_refused_unless_forced(tmp_path):
    run = make_run(tmp_path / "runs")
    out = tmp_path / "kept"
    KEEP["main"]([str(run), "--out", str(out)])
    (out / "pqda-s1" / "final").mkdir()
    (out / "pqda-s1" / "final" / "episodes.csv").write_text("mode,return\n")
    resumed = LOG + "2026-12-20T16:00:00Z start runs/study/pqda-s1 resume=true\n"
    (tmp_path / "runs" / "pqda-s1.log").write_text(resumed)
    KEEP["main"]([str(run), "--out", str(out)])  # the same run, resumed: kept again, its final evaluation stays
    assert (out / "pqda-s1" / "final" / "episodes.csv").is_file()
    restarted = resumed + "2026-12-21T09:00:00Z start runs/study/pqda-s1 resume=false threads=2\n"
    (tmp_path / "runs" / "pqda-s1.log").write_text(restarted)  # started from zero again in the same folder
    with pytest.raises(FileExistsError, match=r"another run of the same name .*2026-12-20T13:36:23Z.*"
                                              r"2026-12-21T09:00:00Z.*--force"):
        KEEP["main"]([str(run), "--out", str(out)])
    assert (out / "pqda-s1.log").read_text() == KEEP["condense_log"](resumed)  # untouched
    KEEP["main"]([str(run), "--out", str(out), "--force"])
    assert not (out / "pqda-s1" / "final").exists()  # it evaluated the other run
    assert KEEP["started_at"]((out / "pqda-s1.log").read_text()) == "2026-12-21T09:00:00Z"


def test_started_at_reads_the_last_start_from_zero():
    assert KEEP["started_at"]("precision=auto\n") is None  # no start line: nothing to compare, kept again
    assert KEEP["started_at"](LOG) == "2026-12-20T13:36:23Z"  # its resume=true start is the same run
