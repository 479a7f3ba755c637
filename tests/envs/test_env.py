"""The pixel DMControl env factory: specs, shapes, dtypes, action repeat, errors, parallel workers."""

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from torchrl_pqda.envs import TASKS, make_env, pixel_physics

REQUIRED_TASKS = [
    "cartpole-swingup", "finger-spin", "walker-stand", "walker-walk", "cheetah-run", "reacher-easy",
    "ball_in_cup-catch",
]


def test_required_tasks_are_known():
    assert set(REQUIRED_TASKS) <= set(TASKS)


def test_unknown_task_lists_known_ones():
    with pytest.raises(ValueError, match="cartpole-swingup") as err:
        make_env("cartpole-fly")
    assert "cartpole-fly" in str(err.value)


@pytest.mark.parametrize("task", ["cartpole-swingup", "walker-walk"])
def test_specs_shapes_and_dtypes(task):
    env = make_env(task, seed=0, render_quality="fast")
    check_env_specs(env)
    td = env.rollout(4)
    assert td["pixels"].shape == (4, 9, 84, 84)
    assert td["pixels"].dtype == torch.uint8
    assert td["next", "pixels"].dtype == torch.uint8
    assert td["action"].dtype == torch.float32 and td["next", "reward"].dtype == torch.float32
    assert td["next", "step_count"][-1].item() == 4
    # the newest frame of the stack is the last 3 channels: consecutive stacks shift by one frame
    assert torch.equal(td["next", "pixels"][0, 3:], td["next", "pixels"][1, :6])


def test_frames_are_rendered_at_84_and_differ_from_step_to_step():
    env = make_env("cartpole-swingup", seed=0, render_quality="fast", frame_stack=1)
    td = env.rollout(3)
    assert td["pixels"].shape == (3, 3, 84, 84)
    assert not torch.equal(td["pixels"][0], td["next", "pixels"][-1])


@pytest.mark.parametrize("repeat", [1, 3])
def test_action_repeat_counts_physics_steps(repeat):
    env = make_env("cartpole-swingup", seed=0, action_repeat=repeat, render_quality="fast")
    td = env.reset()
    physics = pixel_physics(env)
    t0 = physics.data.time
    env.rand_step(td)
    assert physics.data.time - t0 == pytest.approx(repeat * physics.model.opt.timestep)


def test_default_action_repeats_follow_dmcgb():
    assert TASKS["cartpole-swingup"]["action_repeat"] == 8
    assert TASKS["finger-spin"]["action_repeat"] == 2
    assert TASKS["walker-walk"]["action_repeat"] == 4


def test_episode_is_1000_physics_steps():
    env = make_env("cartpole-swingup", seed=0, render_quality="fast", action_repeat=8)
    td = env.rollout(1000, break_when_any_done=True)
    assert td.shape[0] == 1000 // 8 + (1000 % 8 > 0)
    assert td["next", "truncated"][-1].item() and not td["next", "terminated"].any()


def test_seeded_initial_state_is_reproducible():
    a = make_env("walker-walk", seed=3, render_quality="fast").reset()["pixels"]
    b = make_env("walker-walk", seed=3, render_quality="fast").reset()["pixels"]
    c = make_env("walker-walk", seed=4, render_quality="fast").reset()["pixels"]
    assert torch.equal(a, b) and not torch.equal(a, c)


def test_fast_rendering_changes_the_look():
    std = make_env("walker-walk", seed=0).reset()["pixels"]
    fast = make_env("walker-walk", seed=0, render_quality="fast").reset()["pixels"]
    assert std.shape == fast.shape and not torch.equal(std, fast)
    with pytest.raises(ValueError, match="render_quality"):
        make_env("walker-walk", render_quality="ultra")


@pytest.mark.slow
def test_parallel_env_specs_and_distinct_workers():
    env = make_env("cartpole-swingup", seed=0, render_quality="fast", num_envs=2)
    try:
        check_env_specs(env)
        td = env.rollout(3)
        assert td.shape == (2, 3)
        assert td["pixels"].dtype == torch.uint8
        assert not torch.equal(td["pixels"][0], td["pixels"][1])  # seed + i per worker
    finally:
        env.close()


def test_parallel_env_refuses_a_shared_mask_instance():
    from torchrl.envs import Transform

    with pytest.raises(TypeError, match="factory"):
        make_env("cartpole-swingup", num_envs=2, mask=Transform())


def test_pixels_match_a_direct_dm_control_render():
    env = make_env("cartpole-swingup", seed=0, render_quality="fast", frame_stack=1)
    td = env.reset()
    frame = pixel_physics(env).render(84, 84, camera_id=0)
    np.testing.assert_array_equal(td["pixels"].permute(1, 2, 0).numpy(), frame)


def test_base_env_exposes_physics_render_kwargs_and_distraction():
    # what GTMaskTransform and the tests read, through TorchRL's documented attribute forwarding of wrappers
    env = make_env("cartpole-swingup", seed=0, render_quality="fast", image_size=48, look="color_easy")
    base = env.base_env
    assert base.render_kwargs == {"height": 48, "width": 48, "camera_id": 0}
    assert pixel_physics(env) is base.physics and base.physics.model.ptr is not None
    assert type(base.distraction).__name__ == "VisualDistraction"
