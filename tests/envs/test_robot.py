"""The robot tasks: staged rewards on hand-placed states, control, looks vs GT masks, specs, workers."""

import numpy as np
import pytest
import torch
from scipy import ndimage
from torchrl.envs.utils import check_env_specs

from torchrl_pqda.envs import make_env, robot
from torchrl_pqda.transforms.gt_mask import GTMaskTransform

TASKS = ["robot-reach", "robot-peg_in_box"]


def _place(env, grip, box=None, target=None):
    physics = env.physics
    env.task.set_gripper(physics, grip)
    if box is not None:
        physics.named.data.mocap_pos["box"] = box
    if target is not None:
        physics.named.data.mocap_pos["target"] = target
    physics.forward()


@pytest.mark.parametrize(
    "where, peg_tip",
    [("far away", (-0.15, -0.12, 0.20)), ("above the box", (0.10, 0.05, 0.15)),
     ("in the box", (0.10, 0.05, 0.005)), ("beside the gate", (0.10 + 0.06, 0.05, 0.10))],
)
def test_peg_in_box_reward_matches_the_staged_formula(where, peg_tip):
    env = robot.load("peg_in_box", seed=0)
    env.reset()
    box = np.array([0.10, 0.05, 0.0])
    action = np.array([0.5, 0.0, -0.5])
    env.task.before_step(action, env.physics)  # the reward's -|a|^2 reads the last action
    _place(env, np.add(peg_tip, (0, 0, robot._PEG_BELOW)), box=box)
    target = box + (0, 0, 0.005)  # centre of the box's floor
    d_xy = np.linalg.norm(np.subtract(peg_tip, target)[:2])
    d_xyz = np.linalg.norm(np.subtract(peg_tip, target))
    expected = -0.5 - 4 * d_xy + ((10 - 20 * d_xyz) if d_xy <= 0.05 else 0.0)
    assert env.task.get_reward(env.physics) == pytest.approx(expected, abs=1e-6)
    if where == "in the box":
        assert expected == pytest.approx(9.5) and env.task.is_success(env.physics)
    if where == "beside the gate":
        assert expected == pytest.approx(-0.5 - 0.24)  # 6 cm off in xy: no bonus


def test_peg_cannot_pass_through_the_box_wall():
    # the arm collides: pushing the peg down onto a wall stops it on the wall's top (7 cm), not on the table
    env = robot.load("peg_in_box", seed=0)
    env.reset()
    _place(env, (0.10 + 0.04, 0.05, 0.25), box=(0.10, 0.05, 0.0))
    for _ in range(20):
        env.step([0.0, 0.0, -1.0])
    assert env.physics.named.data.site_xpos["peg_tip"][2] > 0.06


def test_reach_reward_is_minus_distance_and_success_within_5cm():
    env = robot.load("reach", seed=0)
    env.reset()
    target = np.array([0.05, -0.05, 0.15])
    for offset, success in ((0.03, True), (0.1, False)):
        _place(env, target + (0, offset, 0), target=target)
        assert env.task.get_reward(env.physics) == pytest.approx(-offset, abs=1e-6)
        assert env.task.is_success(env.physics) is success


def test_reach_position_deltas_drive_the_gripper_to_the_target():
    env = robot.load("reach", seed=3)
    ts = env.reset()
    for _ in range(robot.EPISODE_LENGTH):
        delta = ts.observation["target"] - ts.observation["grip"]
        ts = env.step(np.clip(delta / robot.MAX_DELTA, -1, 1))
    assert env.task.is_success(env.physics) and ts.last()


@pytest.mark.parametrize("task", TASKS)
def test_test_looks_change_background_and_leave_robot_and_objects_alone(task):
    def first_frame(mode):
        env = make_env(task, seed=0, look=mode, frame_stack=1, render_quality="fast", mask=GTMaskTransform())
        td = env.reset()
        return td["pixels"].permute(1, 2, 0).numpy().astype(int), td["mask"][0].numpy().astype(bool)

    train, mask = first_frame("train")
    assert 0.02 < mask.mean() < 0.5  # robot, peg, box / target are foreground; table, floor, skybox are not
    inner = ndimage.binary_erosion(mask, iterations=1)  # edge pixels mix foreground and background
    outer = ~ndimage.binary_dilation(mask, iterations=1)
    assert (train[outer] > 200).all(axis=-1).mean() > 0.5  # the train look is white
    for look in ("test1", "test2", "test3", "test4", "test5"):
        frame, look_mask = first_frame(look)
        np.testing.assert_array_equal(look_mask, mask)
        assert np.abs(frame[inner] - train[inner]).max() <= 2, look
        assert np.abs(frame[outer] - train[outer]).max(axis=-1).mean() > 40, look
        # the background takes the look's colour (lit: dimmer than the material, hue kept)
        rgb = np.asarray(robot.LOOK_COLORS[look])
        median = np.median(frame[outer], axis=0)
        assert np.argmax(median) == np.argmax(rgb) or np.isclose(rgb.max(), rgb).sum() > 1, (look, median)


@pytest.mark.parametrize("mode", ["train", "test3"])
def test_specs_for_train_and_a_test_look(mode):
    env = make_env("robot-peg_in_box", seed=0, look=mode, render_quality="fast")
    check_env_specs(env)
    td = env.rollout(3)
    assert td["pixels"].shape == (3, 9, 84, 84) and td["pixels"].dtype == torch.uint8
    assert td["action"].shape == (3, 3)


def test_episode_length_counts_agent_steps_and_action_repeat_shares_it():
    env = make_env("robot-reach", seed=0, frame_stack=1, render_quality="fast", action_repeat=2)
    td = env.rollout(100, break_when_any_done=True)
    assert td.shape == (robot.EPISODE_LENGTH // 2,) and td["next", "done"][-1].item()


@pytest.mark.slow
def test_seeded_and_parallel_workers_differ():
    one = make_env("robot-peg_in_box", seed=5, frame_stack=1, render_quality="fast").reset()["pixels"]
    again = make_env("robot-peg_in_box", seed=5, frame_stack=1, render_quality="fast").reset()["pixels"]
    assert torch.equal(one, again)
    env = make_env("robot-peg_in_box", seed=5, look="test2", num_envs=2, render_quality="fast", frame_stack=1)
    try:
        td = env.rollout(2)
        assert td.shape == (2, 2) and td["pixels"].shape == (2, 2, 3, 84, 84)
        assert not torch.equal(td["pixels"][0, 0], td["pixels"][1, 0])  # seeds 5 and 6: different boxes
    finally:
        env.close()


def test_unknown_look_lists_the_valid_ones():
    with pytest.raises(ValueError, match="test5") as err:
        make_env("robot-reach", look="color_easy")
    assert "color_easy" in str(err.value)
    with pytest.raises(ValueError, match="known tasks"):
        make_env("robot-stack")
