"""The looks registry: names per task family, data sources, custom looks through make_env, picklable looks."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from torchrl_pqda.envs import LOOKS, Look, get_look, make_env
from torchrl_pqda.envs.looks import (
    DCS_MODES,
    MODES,
    ROBOT_LOOKS,
    BenchmarkLook,
    DistractingCSLook,
    RobotLook,
    looks_for,
)


def test_one_registry_for_benchmark_modes_and_robot_looks():
    assert set(LOOKS) == set(MODES) | set(ROBOT_LOOKS) | set(DCS_MODES)
    assert looks_for("dmc") == [*MODES, *DCS_MODES] and looks_for("robot") == list(ROBOT_LOOKS)
    assert isinstance(LOOKS["cvdmc_color_hard_video_easy"], BenchmarkLook) and isinstance(LOOKS["test4"], RobotLook)
    assert isinstance(LOOKS["distracting_cs_0.4"], DistractingCSLook)
    with pytest.raises(ValueError, match="for robot tasks, not dmc tasks"):
        get_look(LOOKS["test1"], family="dmc")
    with pytest.raises(TypeError, match="look must be"):
        get_look(3)


def test_sources_go_only_where_the_look_uses_them(tmp_path):
    missing = tmp_path / "nowhere"
    assert get_look("color_easy", video_dir=missing).video_dir is None  # no video level: not opened, not kept
    assert get_look("train", video_dir=missing) is LOOKS["train"]
    with pytest.raises(FileNotFoundError, match="nowhere"):
        get_look("cvdmc_color_easy_video_hard", video_dir=missing)
    with pytest.raises(ValueError, match="shows no video"):
        BenchmarkLook("color_hard", video_dir=str(missing))
    with pytest.raises(ValueError, match="no distraction"):
        BenchmarkLook("train")


def test_looks_pickle_for_parallel_workers():
    for look in (LOOKS["train"], LOOKS["cvdmc_color_easy_video_easy"], LOOKS["test2"]):
        assert pickle.loads(pickle.dumps(look)) == look


@dataclasses.dataclass(frozen=True)
class Inverted(Look):
    """A custom look: every frame inverted."""

    name: str = "inverted"

    def __call__(self, seed: int = 0):
        return self

    def reset(self, physics) -> None:
        pass

    def apply(self, frame: np.ndarray, physics) -> np.ndarray:
        return 255 - frame


def test_a_custom_look_plugs_into_make_env():
    plain = make_env("cartpole-swingup", seed=0, frame_stack=1, image_size=32, render_quality="fast")
    custom = make_env("cartpole-swingup", seed=0, frame_stack=1, image_size=32, render_quality="fast", look=Inverted())
    assert (custom.reset()["pixels"] == 255 - plain.reset()["pixels"]).all()
