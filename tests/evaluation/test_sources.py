"""Evaluation integrity: test sources disjoint from training sources, one clip set per video level,
clips walked in order from the first episode, and every results table naming the source of each mode."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from tensordict.nn import TensorDictModule

from torchrl_pqda.data.backgrounds import SkimageBackground, background_frames
from torchrl_pqda.envs import LOOKS, get_look, make_env
from torchrl_pqda.envs.looks import MODES, VIDEO_MODES
from torchrl_pqda.evaluation import evaluate, mode_env_factory
from torchrl_pqda.evaluation.sources import EvalSources, check_disjoint, sources_table, training_frames
from torchrl_pqda.media import SKIMAGE_TEST_PHOTOS, SKIMAGE_TRAIN_PHOTOS, FrameSource
from torchrl_pqda.runner.config import compose

ROOT = Path(__file__).resolve().parents[2]
ENV_CFG = {"task": "cartpole-swingup", "frame_stack": 1, "action_repeat": 8, "image_size": 32,
           "render_quality": "fast"}
COLOR_KEYS = ("self_rgb", "skybox_rgb", "grid_rgb1", "grid_rgb2")


def _clips(folder: Path, n: int, first: int = 0) -> Path:
    """``n`` clips ``video{i}.mp4`` of one flat colour each (clip ``i``: grey level ``35 * (first + i + 1)``)."""
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        w = cv2.VideoWriter(str(folder / f"video{i}.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 25, (32, 32))
        for _ in range(3):
            w.write(np.full((32, 32, 3), 35 * (first + i + 1), np.uint8))
        w.release()
    return folder


def _color_file(path: Path, n: int = 100) -> Path:
    torch.save([{k: np.array([i / n, 0.5, 0.2]) for k in COLOR_KEYS} for i in range(n)], path)
    return path


def _dmcgb_root(root: Path) -> Path:
    _clips(root / "video_easy", 2)
    _clips(root / "video_hard", 3, first=2)
    _color_file(root / "color_easy.pt")
    _color_file(root / "color_hard.pt")
    return root


def _policy() -> TensorDictModule:
    return TensorDictModule(lambda p: torch.zeros(*p.shape[:-3], 1), ["pixels"], ["action"])


# ------------------------------------------------------------------------------------- training vs test
def test_embedded_test_videos_are_no_embedded_training_source():
    assert not set(SKIMAGE_TRAIN_PHOTOS) & set(SKIMAGE_TEST_PHOTOS)
    train = background_frames("skimage")  # what augment.background=skimage pastes
    assert train == SkimageBackground(pool_size=4, size=8).frames
    for level in VIDEO_MODES:
        shown = EvalSources().video_frames(level)
        assert shown == LOOKS[level].video_frames and [p.name for p in shown.items] == list(SKIMAGE_TEST_PHOTOS)
        assert shown.shared_with(train) == []
    presets = sorted(p.stem for p in (ROOT / "configs" / "algo").glob("*.yaml"))
    trained = {p: training_frames(compose(f"algo={p}")) for p in presets}
    for preset in presets:  # every preset with its defaults passes for every mode
        check_disjoint(trained[preset], EvalSources(), MODES)
    assert trained["pqda"] == trained["svea"] == {"augment.background": train} and trained["sac"] == {}
    assert trained["soda"] == trained["sgqn"] == {"augment.background": train}  # a list of kinds; SGQN's overlay


def _augment(kind: str, background) -> dict:
    """A config's augment section, as configs/config.yaml writes it (resolved)."""
    return {"augment": {"kind": kind, "background": background, "kinds": {
        "fbda": {"_target_": "torchrl_pqda.transforms.FBDATransform", "background": background},
        "overlay": {"_target_": "torchrl_pqda.transforms.RandomOverlay", "background": background},
        "conv": {"_target_": "torchrl_pqda.transforms.RandomConv"}}}}


def test_an_evaluation_on_the_augmentation_source_is_refused(tmp_path):
    clips = _clips(tmp_path / "clips", 2)
    cfg = _augment("fbda", str(clips))
    with pytest.raises(ValueError, match=r"video_hard would be evaluated on training backgrounds.*"
                                         r"shares 2 of its 2 files with augment.background.*video0.mp4"):
        check_disjoint(training_frames(cfg), EvalSources(video_hard=clips), ["train", "cvdmc_color_easy_video_hard"])
    check_disjoint(training_frames(cfg), EvalSources(video_hard=clips), ["video_easy", "color_hard"])  # not shown
    copy = shutil.copytree(clips, tmp_path / "copy")  # the same files elsewhere
    with pytest.raises(ValueError, match="video_easy would be evaluated on training backgrounds"):
        check_disjoint(training_frames(cfg), EvalSources(video_easy=copy), ["video_easy"])
    parent = _augment("overlay", str(tmp_path))  # a folder holding them
    with pytest.raises(ValueError, match="shares 2 of its 2 files"):
        check_disjoint(training_frames(parent), EvalSources(video_hard=clips), ["video_hard"])
    node = {"_target_": "torchrl_pqda.data.backgrounds.VideoFolderBackground", "root": str(clips), "size": 8}
    built = {"augment": {"kind": "fbda", "background": "skimage", "kinds": {"fbda": {"background": node}}}}
    with pytest.raises(ValueError, match="augment.kinds.fbda.background"):  # a _target_ node is built and read
        check_disjoint(training_frames(built), EvalSources(video_hard=clips), ["video_hard"])
    assert training_frames(_augment("conv", str(clips))) == {}  # pastes nothing
    legacy = {"augment": {"kind": "bg_only", "background": str(clips)}}  # a checkpoint from before augment.kinds
    assert training_frames(legacy)["augment.background"].items == FrameSource.videos(clips).items
    other = _clips(tmp_path / "other", 2, first=5)  # other clips: no error
    check_disjoint(training_frames(cfg), EvalSources(video_hard=other), ["video_hard"])


@pytest.mark.slow
def test_the_recipe_refuses_before_training(tmp_path):
    clips = _clips(tmp_path / "clips", 2)
    run_dir = tmp_path / "run"
    cmd = [sys.executable, str(ROOT / "recipes" / "pqda_sac.py"), "budget=smoke", f"run_dir={run_dir}",
           f"augment.background={clips}", f"eval.video_hard_dir={clips}", "eval.looks=[video_hard]"]
    env = {**os.environ, "MUJOCO_GL": "egl", "RL_WARNINGS": "False", "HYDRA_FULL_ERROR": "1"}
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode != 0
    assert "video_hard would be evaluated on training backgrounds" in proc.stderr
    assert not (run_dir / "scalars").exists() and not (run_dir / "checkpoint.pt").exists()  # nothing ran


# ------------------------------------------------------------------------------------ one set per level
def test_each_video_level_takes_its_own_clip_set_from_a_dmcgb_root(tmp_path):
    root = _dmcgb_root(tmp_path / "dmcgb")
    src = EvalSources.from_paths(root)
    assert (len(src.video_frames("video_easy")), len(src.video_frames("video_hard"))) == (2, 3)
    look = src.look("cvdmc_color_hard_video_easy")
    assert (look.video_dir, look.color_file) == (str(root / "video_easy"), str(root / "color_hard.pt"))
    assert src.look("video_hard")(0).clips.num_clips == 3 and src.look("train") is LOOKS["train"]
    assert src.describe("video_hard") == {"video_source": f"{root / 'video_hard'}: 3 videos (of DMC-GB's 100)",
                                          "color_source": ""}
    assert src.describe("color_easy")["color_source"] == f"{root / 'color_easy.pt'}: 100 sets"
    # a folder per part overrides the root's
    other = _clips(tmp_path / "mine", 1)
    assert len(EvalSources.from_paths(root, video_hard_dir=other).video_frames("video_hard")) == 1
    assert EvalSources.from_paths(video_easy_dir=other).video_hard is None  # no root: embedded elsewhere
    shutil.rmtree(root / "video_easy")
    with pytest.raises(FileNotFoundError, match="missing.*video_easy.*make data"):
        EvalSources.from_paths(root)
    assert EvalSources.from_paths(root, video_easy_dir=other).video_easy == str(other)
    with pytest.raises(FileNotFoundError, match="nowhere"):
        EvalSources.from_paths(tmp_path / "nowhere")


def test_dmcgb_clip_sets_where_the_data_is(dmcgb_root):
    src = EvalSources.from_paths(dmcgb_root)
    easy, hard = src.video_frames("video_easy"), src.video_frames("video_hard")
    assert len(easy) >= 2 and len(hard) >= 5 and not set(easy.items) & set(hard.items)
    assert src.look("video_easy")(0).clips.frame(0, 0, (84, 84)).shape == (84, 84, 3)
    check_disjoint(training_frames({"augment": {"kind": "fbda", "background": "skimage"}}), src, MODES)


# ------------------------------------------------------------------------------------------- clip walk
def test_clips_are_walked_in_order_and_the_first_episode_gets_the_first_clip(tmp_path):
    clips = _clips(tmp_path / "clips", 3)
    env = make_env("cartpole-swingup", seed=4, look=get_look("video_hard", video_dir=clips), frame_stack=1,
                   image_size=16, render_quality="fast")  # construction resets once (set_seed)
    walk = env.base_env.distraction
    shown, corner = [], []
    for _ in range(6):  # episodes as evaluate runs them: one rollout each
        td = env.rollout(2, _policy(), break_when_any_done=True)
        shown.append(walk.clip_index)
        corner.append(int(td["pixels"][0, :, 0, 0].float().mean()))  # sky pixel: the clip's grey level
    assert shown == [1, 2, 0, 1, 2, 0]  # seed 4 starts at 4 % 3; 3 episodes show each of 3 clips once
    assert corner[:3] == pytest.approx([70, 105, 35], abs=8)  # the first episode's frames are clip 1's
    env.reset()
    env.reset()  # resets with no step between them are one episode
    assert walk.episode == 6


def test_the_first_episode_gets_the_first_colour_draw(tmp_path):
    colors = _color_file(tmp_path / "color_hard.pt")
    env = make_env("cartpole-swingup", seed=7, look=get_look("color_hard", color_file=colors), frame_stack=1,
                   image_size=16, render_quality="fast")
    env.rollout(2, _policy())
    first = np.random.RandomState(7).randint(100)  # DMC-GB: sets[RandomState(seed).randint(len(sets))]
    np.testing.assert_allclose(env.base_env.distraction.episode_colors["self_rgb"], [first / 100, 0.5, 0.2])


def test_envs_side_by_side_share_one_walk(tmp_path):
    look = get_look("video_hard", video_dir=_clips(tmp_path / "clips", 4)).for_workers(2)
    assert look.clip_stride == 2 and LOOKS["color_hard"].for_workers(2) is LOOKS["color_hard"]
    workers = [look(seed=9 + i) for i in range(2)]  # make_env seeds worker i with seed + i
    assert [w.clip_for(e) for e in range(2) for w in workers] == [1, 2, 3, 0]  # 4 episodes, 4 clips, once each
    with pytest.raises(ValueError, match="clip_stride"):
        get_look("video_hard").__class__("video_hard", clip_stride=0)


# ---------------------------------------------------------------------------------- sources in results
def test_records_and_tables_name_the_source_of_each_mode(tmp_path):
    clips = _clips(tmp_path / "clips", 2)
    src = EvalSources(video_hard=str(clips))
    recs = evaluate(_policy(), mode_env_factory(ENV_CFG, sources=src),
                    ["train", "video_easy", "cvdmc_color_hard_video_hard"], episodes=1, seed=0, sources=src,
                    max_steps=2)
    by_mode = {r["mode"]: r for r in recs}
    assert by_mode["train"]["video_source"] == by_mode["train"]["color_source"] == ""
    assert by_mode["video_easy"]["video_source"] == (
        "embedded: 5 scikit-image photographs (chelsea, coffee, gravel, retina, rocket)")
    assert (by_mode["cvdmc_color_hard_video_hard"]["video_source"],
            by_mode["cvdmc_color_hard_video_hard"]["color_source"]) == (f"{clips}: 2 videos", "seeded noise model")
    table = sources_table(recs)
    assert "| video_easy | embedded: 5 scikit-image" in table and "| train |" not in table
    with pytest.raises(ValueError, match="different sources"):
        sources_table([*recs, {**by_mode["video_easy"], "video_source": "elsewhere"}])
    assert sources_table([{"mode": "train"}]) == ""  # records of files written before the columns


def test_records_name_the_clip_each_episode_showed(tmp_path):
    src = EvalSources(video_hard=str(_clips(tmp_path / "clips", 3)))
    corners = []  # the sky pixel of every frame the policy saw: the clip's grey level
    policy = TensorDictModule(lambda p: (corners.append(float(p[..., 0, 0].float().mean())), torch.zeros(1))[1],
                              ["pixels"], ["action"])
    recs = evaluate(policy, mode_env_factory(ENV_CFG, sources=src), ["train", "video_hard"], episodes=4, seed=4,
                    sources=src, max_steps=2)
    clips = [r["clip"] for r in recs if r["mode"] == "video_hard"]
    assert [r["clip"] for r in recs if r["mode"] == "train"] == [""] * 4
    assert clips == [1, 2, 0, 1]  # seed 4 starts at 4 % 3, one clip per episode, in order
    assert corners[8::2] == pytest.approx([35 * (c + 1) for c in clips], abs=8)  # the frames are those clips'
    assert sources_table(recs).splitlines()[-1] == f"| video_hard | {src.describe('video_hard')['video_source']} | – | 3 |"


def test_aggregate_writes_the_sources_under_its_final_table(tmp_path):
    import runpy

    from torchrl_pqda.evaluation import write_csv

    recs = [{"checkpoint": "c", "preset": "pqda", "task": "t", "train_seed": 0, "env_seed": 42, "mode": "video_hard",
             "episode": e, "return": 100.0 + e, "length": 1, "video_source": "v: 5 videos", "color_source": ""}
            for e in range(2)]
    write_csv(recs, tmp_path / "eval" / "episodes.csv")
    main = runpy.run_path(str(ROOT / "recipes" / "aggregate.py"))["main"]
    main([str(tmp_path / "eval"), "--out", str(tmp_path / "agg"), "--reps", "10"])
    assert "| video_hard | v: 5 videos | – | – |" in (tmp_path / "agg" / "summary.md").read_text()
