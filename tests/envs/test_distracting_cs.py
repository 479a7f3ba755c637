"""DMC-GB's distracting_cs looks: camera, colours and background at each intensity, seeded, from any clip folder."""

import shutil

import cv2
import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from torchrl_pqda.envs import LOOKS, get_look, make_env, pixel_physics
from torchrl_pqda.envs.distracting_cs import (
    DCS_INTENSITIES,
    DCS_MODES,
    DCS_NUM_VIDEOS,
    SKY_FACE,
    DistractingCS,
)
from torchrl_pqda.envs.recolor import texture_view
from torchrl_pqda.evaluation.sources import EvalSources, check_disjoint
from torchrl_pqda.media import VideoClips


def frame_folders(root, n=10, frames=3):
    """A DAVIS-style folder: ``n`` clips, each a folder of ``frames`` JPEGs of one flat colour (clip i: grey 20 i)."""
    for i in range(n):
        clip = root / f"clip{i:02d}"
        clip.mkdir(parents=True)
        for t in range(frames):
            cv2.imwrite(str(clip / f"{t:05d}.jpg"), np.full((32, 32, 3), 20 * i + 5, np.uint8))
    return root


def test_every_intensity_is_a_registered_look_of_the_dm_control_tasks_only():
    assert DCS_MODES == tuple(f"distracting_cs_{s:g}" for s in DCS_INTENSITIES) and len(DCS_MODES) == 8
    assert all(LOOKS[name].intensity == s for name, s in zip(DCS_MODES, DCS_INTENSITIES))
    with pytest.raises(ValueError, match="Unknown mode 'distracting_cs_0.1' for robot tasks"):
        get_look("distracting_cs_0.1", family="robot")
    with pytest.raises(ValueError, match="intensity must be one of"):
        DistractingCS(0.7, VideoClips(None))


def test_colours_floor_and_skybox_follow_the_intensity_and_the_seed(tmp_path):
    clips = VideoClips(frame_folders(tmp_path / "davis"), max_frames=100)
    env = make_env("cartpole-swingup", seed=0, render_quality="fast")
    physics = pixel_physics(env)
    original = physics.model.mat_rgba[:, :3].copy()
    dcs = DistractingCS(0.1, clips, seed=3)
    dcs.reset(physics)
    rgb = physics.model.mat_rgba[:, :3]
    assert np.all(np.abs(rgb - original) <= 0.1 + 1e-6) and not np.allclose(rgb, original)
    assert physics.named.model.mat_rgba["grid", "a"] == pytest.approx(0.3)  # cartpole's translucent floor
    sky = texture_view(physics.model, "skybox").reshape(-1, SKY_FACE, SKY_FACE, 3)
    assert dcs.clip_index < DCS_NUM_VIDEOS[0.1]  # the first 4 clips at 0.1
    assert np.abs(sky.astype(int) - (20 * dcs.clip_index + 5)).max() <= 2  # its frame on every face
    again = DistractingCS(0.1, clips, seed=3)
    physics.model.mat_rgba[:, :3] = original
    again.reset(physics)
    np.testing.assert_array_equal(physics.model.mat_rgba[:, :3], rgb)  # same seed, same draws
    drawn = set()
    for _ in range(30):
        dcs.reset(physics)
        drawn.add(dcs.clip_index)
    assert drawn == {0, 1, 2, 3}
    wide = DistractingCS(0.3, clips, seed=0)  # from 0.3 on every clip
    assert wide.num_videos == 10


def test_the_camera_moves_within_the_intensitys_bounds_and_the_env_stays_a_torchrl_env():
    train = make_env("cartpole-swingup", seed=1, render_quality="fast")
    start = pixel_physics(train).named.data.cam_xpos[0].copy()
    frames = {}
    for look in ("distracting_cs_0.025", "distracting_cs_0.5"):
        env = make_env("cartpole-swingup", seed=1, render_quality="fast", look=look)
        frames[look] = env.reset()["pixels"]
        physics = pixel_physics(env)
        s = LOOKS[look].intensity
        radius = np.linalg.norm(physics.named.data.cam_xpos[0])
        assert (1 - 0.5 * s) * np.linalg.norm(start) - 1e-6 <= radius <= (1 + 1.5 * s) * np.linalg.norm(start) + 1e-6
        assert physics.named.data.cam_xpos[0][2] >= 0  # the upper quadrant
    check_env_specs(env)
    assert not torch.equal(frames["distracting_cs_0.025"], frames["distracting_cs_0.5"])
    same = make_env("cartpole-swingup", seed=1, render_quality="fast", look="distracting_cs_0.5").reset()["pixels"]
    assert torch.equal(same, frames["distracting_cs_0.5"])  # seeded


def test_sources_give_the_look_its_clip_folder_and_training_on_it_is_refused(tmp_path):
    davis = frame_folders(tmp_path / "davis", n=3)
    sources = EvalSources.from_paths(distracting_cs_dir=davis)
    look = sources.look("distracting_cs_0.2")
    assert look.video_dir == str(davis) and look(0).clips.num_clips == 3
    assert "3 frame folders" in sources.describe("distracting_cs_0.2")["video_source"]
    training = tmp_path / "train"
    shutil.copytree(davis / "clip01", training / "clip01")  # a test clip copied into the training folder
    with pytest.raises(ValueError, match="distracting_cs would be evaluated on training backgrounds"):
        check_disjoint({"augment.background": VideoClips(training).source}, sources, ["distracting_cs_0.1"])
