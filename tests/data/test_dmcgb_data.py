"""Getting DMControl-GB's data: the fetcher against a local mirror, the verifier, and finding the data from a
checkout (tests that need it run wherever it is, and fail rather than skip there)."""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from torchrl_pqda.data import dmcgb
from torchrl_pqda.evaluation.sources import EvalSources
from torchrl_pqda.media import FrameSource
from torchrl_pqda.media.verify import main as verify_main
from torchrl_pqda.media.verify import verify_source

ROOT = Path(__file__).resolve().parents[2]
COLOR_KEYS = ("self_rgb", "skybox_rgb", "grid_rgb1", "grid_rgb2")


def _mirror(root: Path, size: int = 100) -> Path:
    """DMC-GB's layout (``src/env/data``) with tiny stand-in files: 2-frame clips, 100 colour sets each."""
    for rel in dmcgb.layout_files():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if rel.endswith(".pt"):
            torch.save([{k: np.full(3, i / 100) for k in COLOR_KEYS} for i in range(100)], path)
            continue
        w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 25, (size, size))
        for t in range(2):
            w.write(np.full((size, size, 3), (7 * len(rel) + 50 * t) % 256, np.uint8))
        w.release()
    return root


@pytest.fixture(scope="module")
def mirror(tmp_path_factory):
    return _mirror(tmp_path_factory.mktemp("mirror") / "src" / "env" / "data")


def test_layout_is_dmcgbs():
    files = dmcgb.layout_files()
    assert len(files) == 112 and files[:2] == ["color_easy.pt", "color_hard.pt"]
    assert [f for f in files if f.startswith("video_easy/")] == [f"video_easy/video{i}.mp4" for i in range(10)]
    assert sum(f.startswith("video_hard/") for f in files) == 100
    assert dmcgb.DEFAULT_SOURCE.endswith("nicklashansen/dmcontrol-generalization-benchmark/main/src/env/data")


def test_fetch_from_a_file_mirror_verifies_and_prints_the_config_line(mirror, tmp_path, capsys):
    dest = tmp_path / "dmcgb"
    assert dmcgb.main(["fetch", "--dest", str(dest), "--source", mirror.as_uri()]) == 0
    out = capsys.readouterr().out
    assert out.count("fetched ") == 112 and "PROBLEM" not in out
    assert re.search(r"video_hard: .*: 100 videos, 100 decoded, frame size 100x100 \(100\); 2-2 frames per clip: ok",
                     out)
    assert f"eval.dmcgb_root={dest.resolve()}" in out and f"make eval-cvdmc DMCGB_ROOT={dest.resolve()}" in out
    assert (dest / "video_hard" / "video99.mp4").read_bytes() == (mirror / "video_hard" / "video99.mp4").read_bytes()
    assert not list(dest.rglob("*.part"))
    src = EvalSources.from_paths(dest)  # the fetched root is what the evaluation takes
    assert (len(src.video_frames("video_easy")), len(src.video_frames("video_hard"))) == (10, 100)
    # a second fetch keeps what is there
    assert dmcgb.main(["fetch", "--dest", str(dest), "--source", mirror.as_uri()]) == 0
    assert capsys.readouterr().out.count("kept ") == 112


def test_verify_reports_a_broken_or_incomplete_root(mirror, tmp_path, capsys):
    dest = tmp_path / "dmcgb"
    dmcgb.fetch(dest, mirror.as_uri(), log=lambda line: None)
    (dest / "video_easy" / "video3.mp4").write_bytes(b"not a video")
    (dest / "video_hard" / "video7.mp4").unlink()
    assert dmcgb.main(["verify", str(dest)]) == 1
    out = capsys.readouterr().out
    assert "PROBLEM video_easy" in out and "video3.mp4: cannot open video" in out
    assert "PARTIAL video_hard: 99 of DMC-GB's 100 clips, all decode" in out  # fewer clips is not broken
    assert "not a usable DMC-GB data root" in out
    (dest / "video_easy" / "video3.mp4").unlink()  # a partial root (as ours keep) verifies, said partial
    assert dmcgb.main(["verify", str(dest)]) == 0 and "(partial: fewer clips" in capsys.readouterr().out
    with pytest.raises(OSError, match=r"downloading file://.*/no-mirror/color_easy.pt failed"):
        dmcgb.fetch(tmp_path / "other", (tmp_path / "no-mirror").as_uri(), log=lambda line: None)


def test_an_offline_fetch_says_what_to_do_in_a_few_lines(tmp_path, capsys):
    assert dmcgb.main(["fetch", "--dest", str(tmp_path / "d"), "--source", (tmp_path / "none").as_uri()]) == 1
    err = capsys.readouterr().err
    assert "DATA_SOURCE=" in err and "PQDA_DMCGB_ROOT" in err and "Traceback" not in err and len(err.splitlines()) <= 6


def test_small_frames_are_refused(tmp_path):
    _mirror(tmp_path / "small", size=64)
    report = verify_source(FrameSource.videos(tmp_path / "small" / "video_easy"), count=10, min_size=dmcgb.MIN_SIZE)
    assert not report.ok and "frames 64x64, smaller than 100 pixels" in report.problems[0]


def test_verify_command_for_image_and_clip_folders(tmp_path, capsys):
    places = tmp_path / "places365_standard" / "train" / "airfield"
    places.mkdir(parents=True)
    for i in range(3):
        cv2.imwrite(str(places / f"{i:08d}.jpg"), np.full((256, 256, 3), 40 * i, np.uint8))
    assert verify_main(["images", str(places.parent), "--count", "3", "--sample", "2"]) == 0
    assert "3 image files, 2 decoded, frame size 256x256 (2)" in capsys.readouterr().out
    davis = tmp_path / "DAVIS" / "JPEGImages" / "480p" / "bear"
    davis.mkdir(parents=True)
    for i in range(2):
        cv2.imwrite(str(davis / f"{i:05d}.jpg"), np.zeros((48, 64, 3), np.uint8))
    assert verify_main(["clips", str(davis.parent), "--count", "2"]) == 1  # one clip, not two
    out = capsys.readouterr().out
    assert "1 frame folders, 1 decoded, frame size 48x64 (1); 2-2 frames per clip" in out and "expected 2" in out


def test_find_root_takes_the_env_variable_then_the_shared_folder(monkeypatch, tmp_path):
    monkeypatch.setenv(dmcgb.ENV_VAR, str(tmp_path))
    assert dmcgb.find_root() == tmp_path
    monkeypatch.setenv(dmcgb.ENV_VAR, str(tmp_path / "nowhere"))
    with pytest.raises(FileNotFoundError, match="nowhere"):
        dmcgb.find_root()
    monkeypatch.delenv(dmcgb.ENV_VAR)
    found = dmcgb.find_root()
    expected = next(((ROOT / p).resolve() for p in dmcgb.SEARCH if (ROOT / p).is_dir()), None)
    assert found == expected  # relative to the repository, wherever the checkout is, without '..'
    assert found is None or ".." not in found.parts


def test_no_test_or_bench_hard_codes_where_the_data_is():
    pattern = re.compile(r"""["'](/work/|/[^"'\s]*/shared/data)""")  # an absolute path literal
    offenders = [str(p.relative_to(ROOT)) for folder in ("tests", "bench") for p in (ROOT / folder).rglob("*.py")
                 if p.name != Path(__file__).name and pattern.search(p.read_text())]
    assert offenders == []  # they find it through the dmcgb_root fixture / torchrl_pqda.data.dmcgb.find_root


def test_a_data_test_that_skips_where_the_data_is_fails(pytester, tmp_path):
    pytester.makeconftest((ROOT / "tests" / "conftest.py").read_text().replace('pytest_plugins = ["pytester"]', ""))
    pytester.makepyfile(test_data="""
        import pytest

        def test_uses_data(dmcgb_root):
            pytest.skip("pretending the data is missing")
    """)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(dmcgb.ENV_VAR, str(tmp_path))  # the data is there
        pytester.runpytest_inprocess("-p", "no:cacheprovider").assert_outcomes(failed=1)
        mp.setenv(dmcgb.ENV_VAR, "")
        mp.setattr(dmcgb, "SEARCH", ())  # no data anywhere: a clean skip
        pytester.runpytest_inprocess("-p", "no:cacheprovider").assert_outcomes(skipped=1)
