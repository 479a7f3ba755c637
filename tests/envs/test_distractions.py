"""Benchmark modes (DMControl-GB colour/video, CVDMC): each changes the frame where it should, seeded, spec-checked."""

from __future__ import annotations

import colorsys
from pathlib import Path

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from torchrl_pqda.envs import get_look, make_env
from torchrl_pqda.envs.chroma_key import green_screen_mask
from torchrl_pqda.envs.color_sets import load_color_file
from torchrl_pqda.envs.dmc import pixel_physics
from torchrl_pqda.envs.looks import CVDMC_MODES, MODES, BenchmarkLook, modes_from_arg, parse_mode
from torchrl_pqda.envs.recolor import DEFAULT_COLORS, ModelColors
from torchrl_pqda.media import VideoClips

TASK = "walker-walk"
SIZE = 64


def _env(mode: str, seed: int = 0, **kw):
    kw.setdefault("render_quality", "fast")  # no reflections: agent/floor pixels comparable across modes
    return make_env(TASK, seed=seed, look=mode, frame_stack=1, image_size=SIZE, **kw)


def _first_frame_and_regions(env):
    """The reset frame (HWC uint8) and boolean masks of agent, skybox and floor pixels (ground truth)."""
    frame = env.reset()["pixels"].permute(1, 2, 0).numpy()
    physics = pixel_physics(env)
    seg = physics.render(SIZE, SIZE, camera_id=0, segmentation=True)
    obj, typ = seg[..., 0], seg[..., 1]
    geom = typ == 5  # mjOBJ_GEOM
    body = np.where(geom, physics.model.geom_bodyid[np.clip(obj, 0, None)], -1)
    agent = geom & (body != 0)
    floor = geom & (body == 0)
    sky = obj == -1
    return frame, {"agent": agent, "floor": floor, "sky": sky}


@pytest.fixture(scope="module")
def train_view():
    return _first_frame_and_regions(_env("train"))


def _diff(a, b, region):
    return np.abs(a.astype(int) - b.astype(int)).sum(-1)[region]


def test_unknown_mode_lists_valid_modes():
    with pytest.raises(ValueError, match="valid modes: .*cvdmc_color_hard_video_hard"):
        make_env(TASK, look="colour_easy")
    with pytest.raises(TypeError, match="look must be"):
        make_env(TASK, look=BenchmarkLook("color_easy")(0))  # a distraction, not a look (a factory of them)


def test_parse_mode_grid():
    assert [parse_mode(m) for m in CVDMC_MODES] == [
        ("color_easy", "video_easy", True), ("color_easy", "video_hard", True),
        ("color_hard", "video_easy", True), ("color_hard", "video_hard", True),
    ]
    assert modes_from_arg("dmcgb,train") == ["color_easy", "color_hard", "video_easy", "video_hard", "train"]


def test_train_mode_untouched(train_view):
    env = _env("train")
    assert env.base_env.distraction is None
    frame, _ = _first_frame_and_regions(env)
    np.testing.assert_array_equal(frame, train_view[0])


def test_model_colors_defaults_reproduce_dm_control_textures():
    from dm_control import suite

    physics = suite.load("cartpole", "swingup").physics
    colors = ModelColors(physics)
    original = {k: v.copy() for k, v in colors._views.items()}
    colors.current = {k: np.zeros(3) for k in DEFAULT_COLORS}  # force a rebuild with the defaults
    colors.set(DEFAULT_COLORS)
    for name, tex in original.items():
        assert np.abs(colors._views[name].astype(int) - tex.astype(int)).max() <= 1, name


@pytest.mark.parametrize("mode", ["color_easy", "color_hard"])
def test_color_modes_recolour_agent_sky_and_floor(mode, train_view):
    frame, regions = _first_frame_and_regions(_env(mode))
    base = train_view[0]
    for region in ("agent", "sky", "floor"):
        d = _diff(frame, base, regions[region] & train_view[1][region])
        assert d.mean() > 6, (mode, region, d.mean())


@pytest.mark.parametrize("mode", ["video_easy", "video_hard", "cvdmc_color_hard_video_hard"])
def test_video_modes_replace_background_only(mode, train_view):
    env = _env(mode)
    frame, regions = _first_frame_and_regions(env)
    base, base_regions = train_view
    sky = regions["sky"] & base_regions["sky"]
    floor = regions["floor"] & base_regions["floor"]
    agent = regions["agent"] & base_regions["agent"]
    # background pixels come from the video frame
    bg = env.base_env.distraction.background(0, (SIZE, SIZE))
    assert (frame[sky] == bg[sky]).all(-1).mean() > 0.95
    if parse_mode(mode)[1] == "video_hard":
        assert (frame[floor] == bg[floor]).all(-1).mean() > 0.9
    else:
        np.testing.assert_array_equal(frame[floor], base[floor])  # video_easy keeps the floor
    # agent pixels never come from the video (ground-truth segmentation)
    assert not (frame[agent] == bg[agent]).all(-1).any()
    if not parse_mode(mode)[2]:  # DMC-GB video modes leave the agent exactly as rendered in train
        assert (frame[agent] == base[agent]).all(-1).mean() > 0.97


def test_seeded_reproducibility_and_new_look_per_episode():
    mode = "cvdmc_color_easy_video_hard"
    a, b, c = _env(mode, seed=3), _env(mode, seed=3), _env(mode, seed=4)
    def zero(td):
        return td.set("action", torch.zeros(a.action_spec.shape))

    ra, rb, rc = (e.rollout(3, zero, break_when_any_done=False)["pixels"] for e in (a, b, c))
    torch.testing.assert_close(ra, rb, rtol=0, atol=0)
    assert not torch.equal(ra, rc)
    dist = a.base_env.distraction
    first = (dist.episode_colors["self_rgb"].copy(), dist.clip_index, dict(dist.clip_state))
    a.reset()
    second = (dist.episode_colors["self_rgb"], dist.clip_index, dist.clip_state)
    assert not np.allclose(first[0], second[0]) and first[2] != second[2]


def test_factory_seeds_workers_independently():
    f = BenchmarkLook("color_hard")
    d0, d1 = f(0), f(1)
    assert d0.rng.randint(1 << 30) != d1.rng.randint(1 << 30)


@pytest.mark.parametrize("mode", MODES)
def test_check_env_specs(mode):
    env = make_env(TASK, seed=0, look=mode, frame_stack=2, image_size=32, render_quality="fast")
    check_env_specs(env, return_contiguous=True)


def test_green_screen_matches_dmcgb_per_pixel_rule():
    rng = np.random.default_rng(0)
    px = rng.integers(0, 256, (40, 50, 3), dtype=np.uint8)
    px[:10] = (51, 204, 51)  # DMC-GB's green
    expected = np.zeros(px.shape[:2], bool)
    for i, j in np.ndindex(*px.shape[:2]):  # DMC-GB's loop (do_green_screen)
        h, s, v = colorsys.rgb_to_hsv(*(px[i, j] / 255.0))
        h, s, v = h * 360, s * 255, v * 255
        expected[i, j] = 100 <= h <= 185 and 80 <= s <= 255 and 70 <= v <= 255
    np.testing.assert_array_equal(green_screen_mask(px), expected)
    assert expected[:10].all()


def _write_video(path: Path, n: int = 4, size: int = 24) -> None:
    import cv2

    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 25, (size, size))
    for i in range(n):
        w.write(np.full((size, size, 3), 40 * i + 20, np.uint8))
    w.release()


def test_video_sources_folder_davis_and_bad_folders(tmp_path):
    vids = tmp_path / "vids"
    vids.mkdir()
    _write_video(vids / "video0.mp4")
    clips = VideoClips(vids)
    assert clips.kind == "videos" and clips.frame(0, 1, (16, 16)).shape == (16, 16, 3)
    davis = tmp_path / "davis" / "JPEGImages" / "480p"
    import cv2

    for seq in ("bear", "boat"):
        (davis / seq).mkdir(parents=True)
        for i in range(3):
            cv2.imwrite(str(davis / seq / f"{i:05d}.jpg"), np.full((20, 30, 3), 60 * i, np.uint8))
    clips = VideoClips(tmp_path / "davis")
    assert clips.kind == "frames" and clips.num_clips == 2
    assert len({int(clips.frame(1, t, (8, 8))[0, 0, 0]) for t in range(3)}) == 3  # frames advance
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.txt").write_text("no video here")
    with pytest.raises(ValueError, match=str(empty)):
        make_env(TASK, look=get_look("video_hard", video_dir=str(empty)))
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "video0.mp4").write_bytes(b"not a video")
    with pytest.raises(ValueError, match="video0.mp4"):
        VideoClips(broken)
    with pytest.raises(FileNotFoundError, match="nowhere"):
        VideoClips(tmp_path / "nowhere")


def test_dmcgb_color_file_sets_are_used(dmcgb_root):
    sets = load_color_file(dmcgb_root / "color_hard.pt")
    assert len(sets) == 100 and set(sets[0]) == {"self_rgb", "skybox_rgb", "grid_rgb1", "grid_rgb2"}
    env = _env(get_look("color_hard", color_file=str(dmcgb_root / "color_hard.pt")))
    env.reset()
    physics = pixel_physics(env)
    rgba = physics.model.mat_rgba[physics.model.name2id("self", "material")][:3]
    assert any(np.allclose(rgba, s["self_rgb"], atol=1e-6) for s in sets)


def test_dmcgb_video_folder(dmcgb_root):
    clips = VideoClips(dmcgb_root / "video_hard", max_frames=20)
    assert clips.kind == "videos" and clips.num_clips >= 5
    assert clips.frame(0, 25, (84, 84)).shape == (84, 84, 3)
