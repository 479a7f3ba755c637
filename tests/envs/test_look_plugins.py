"""A look of one's own, in one file: registered, then taken by make_env, the recipe's config and eval_cvdmc."""

import runpy
import sys
from pathlib import Path

import pytest
import torch

from torchrl_pqda.envs import LOOKS, Look, load_look_modules, make_env, register_look
from torchrl_pqda.envs.looks import GROUPS, modes_from_arg
from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.config_checks import ConfigError, validate_config

ROOT = Path(__file__).resolve().parents[2]
LOOK_FILE = '''
import dataclasses
from torchrl_pqda.envs import Look, register_look

class Dim:
    def reset(self, physics):
        pass

    def apply(self, frame, physics):
        return frame // 2

@dataclasses.dataclass(frozen=True)
class DimLook(Look):
    def __call__(self, seed=0):
        return Dim()

register_look(DimLook("dim_plugin", family="dmc"), groups=["mine_plugin"])
'''


@pytest.fixture
def look_file(tmp_path):
    path = tmp_path / "dim_plugin_looks.py"
    path.write_text(LOOK_FILE)
    yield path
    LOOKS.pop("dim_plugin", None)
    GROUPS.pop("mine_plugin", None)
    sys.modules.pop("dim_plugin_looks", None)
    if str(tmp_path) in sys.path:
        sys.path.remove(str(tmp_path))


def test_a_registered_look_renders_through_make_env(look_file):
    load_look_modules([look_file])
    assert modes_from_arg("train,mine_plugin") == ["train", "dim_plugin"]
    frames = {}
    for look in ("train", "dim_plugin"):
        env = make_env("cartpole-swingup", seed=0, look=look, frame_stack=1, image_size=32, render_quality="fast")
        frames[look] = env.reset()["pixels"].to(torch.int32)
        env.close()
    assert torch.equal(frames["dim_plugin"], frames["train"] // 2)


def test_the_recipe_config_takes_a_look_file(look_file):
    with pytest.raises(ConfigError, match=r"eval.looks\[0\]='dim_plugin' is not a look of cartpole-swingup"):
        validate_config(compose("budget=smoke", "eval.looks=[dim_plugin]"))
    validate_config(compose("budget=smoke", "eval.looks=[dim_plugin]", f"eval.look_modules=[{look_file}]"))
    with pytest.raises(ConfigError, match=r"eval.look_modules=.*no_such_looks.*cannot be imported"):
        validate_config(compose("budget=smoke", "eval.look_modules=[no_such_looks]"))


def test_eval_cvdmc_takes_a_look_file(look_file, tmp_path):
    from torchrl_pqda.agents import PixelSAC, SACConfig
    from torchrl_pqda.runner.checkpoint import save_agent_checkpoint, spec_from_bounds

    env_cfg = {"task": "cartpole-swingup", "frame_stack": 2, "action_repeat": 8, "image_size": 32,
               "render_quality": "fast"}
    agent = PixelSAC(spec_from_bounds([-1.0], [1.0]), in_channels=6, image_size=32,
                     config=SACConfig(encoder_layers=1, num_filters=4, feature_dim=8, hidden_dim=16))
    save_agent_checkpoint(tmp_path / "a.pt", agent, {"env": env_cfg, "seed": 0})
    main = runpy.run_path(str(ROOT / "recipes" / "eval_cvdmc.py"))["main"]
    recs = main(["--ckpt", str(tmp_path / "a.pt"), "--looks", "train,mine_plugin", "--look-module", str(look_file),
                 "--episodes", "1", "--max-steps", "2", "--out", str(tmp_path / "eval")])
    assert [r["mode"] for r in recs] == ["train", "dim_plugin"]


def test_register_look_refuses_a_taken_name_and_what_is_no_look():
    with pytest.raises(ValueError, match="a look named 'video_hard' is registered already"):
        register_look(Look("video_hard"))
    with pytest.raises(TypeError, match="register_look takes a Look"):
        register_look("dim")
    with pytest.raises(ValueError, match="group 'train' is the name of a look"):
        register_look(Look("other_plugin"), groups=["train"])
    assert "other_plugin" not in LOOKS
    assert register_look(LOOKS["train"]) is LOOKS["train"]  # the same look again: nothing changes
    with pytest.raises(FileNotFoundError, match="look file 'nowhere/looks.py' does not exist"):
        load_look_modules(["nowhere/looks.py"])
