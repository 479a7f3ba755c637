"""Pixel DeepMind Control environments as TorchRL envs, with the DMControl-GB defaults.

``make_env`` returns a :class:`~torchrl.envs.TransformedEnv` whose ``"pixels"`` entry is a uint8
``[3 * frame_stack, 84, 84]`` stack of rendered frames. Action repeat happens inside the dm_control
environment (:class:`ActionRepeatPixels`), so a frame is rendered once per agent step, not once per
physics step as TorchRL's ``frame_skip`` on a pixel ``DMControlEnv`` would.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Literal, Protocol

import numpy as np
import torch
from dm_control import suite
from dm_control.suite.wrappers import pixels
from torchrl.envs import (
    CatFrames,
    Compose,
    DMControlWrapper,
    DoubleToFloat,
    EnvBase,
    ParallelEnv,
    PermuteTransform,
    RewardSum,
    StepCounter,
    Transform,
    TransformedEnv,
)

from torchrl_pqda.envs import robot
from torchrl_pqda.envs.distractions import DistractionFactory

# DMControl-GB action repeats (Hansen et al.): cartpole 8, finger 2, everything else 4.
TASKS: dict[str, dict] = {
    "cartpole-swingup": {"action_repeat": 8},
    "cartpole-balance": {"action_repeat": 8},
    "finger-spin": {"action_repeat": 2},
    "finger-turn_easy": {"action_repeat": 2},
    "walker-stand": {"action_repeat": 4},
    "walker-walk": {"action_repeat": 4},
    "walker-run": {"action_repeat": 4},
    "cheetah-run": {"action_repeat": 4},
    "reacher-easy": {"action_repeat": 4},
    "ball_in_cup-catch": {"action_repeat": 4},
    "hopper-stand": {"action_repeat": 4},
    "quadruped-walk": {"action_repeat": 4, "camera_id": 2},
    **robot.ROBOT_TASKS,  # our table-top arm (torchrl_pqda.envs.robot): 20 substeps inside each agent step
}

RenderQuality = Literal["standard", "fast"]


class FrameDistraction(Protocol):
    """What a visual distraction (colour or video mode) plugs into :class:`ActionRepeatPixels`.

    ``reset`` runs after each physics reset and before the first frame of the episode is rendered (a colour
    mode recolours the model there); ``apply`` receives every rendered ``[H, W, 3]`` uint8 frame and returns
    the frame the agent sees (a video mode composites its background there).
    """

    def reset(self, physics) -> None: ...

    def apply(self, frame: np.ndarray, physics) -> np.ndarray: ...


def parse_task(task: str) -> tuple[str, str]:
    """Split ``"domain-task"`` into dm_control's ``(domain, task)``, refusing unknown tasks."""
    if task not in TASKS:
        raise ValueError(f"Unknown task {task!r}; known tasks: {sorted(TASKS)}.")
    domain, name = task.split("-", 1)
    return domain, name


def set_fast_rendering(physics) -> None:
    """Turn off shadows, reflections and anti-aliasing (about 7x faster software rendering).

    Frames rendered this way are not comparable with published DMControl-GB numbers.
    """
    physics.model.light_castshadow[:] = 0
    physics.model.mat_reflectance[:] = 0
    physics.model.vis.quality.offsamples = 0


class ActionRepeatPixels(pixels.Wrapper):
    """dm_control environment with action repeat inside and one pixel render per agent step.

    Rewards of the repeated physics steps are summed; the episode ends when the inner env's time limit does.
    """

    def __init__(
        self,
        env,
        action_repeat: int,
        render_kwargs: dict,
        distraction: FrameDistraction | None = None,
    ):
        self._action_repeat = action_repeat
        self._distraction = distraction
        super().__init__(env, pixels_only=True, render_kwargs=render_kwargs)

    def reset(self):
        time_step = self._env.reset()
        if self._distraction is not None:
            self._distraction.reset(self._env.physics)
        return self._add_pixel_observation(time_step)

    def step(self, action):
        reward = 0.0
        for _ in range(self._action_repeat):
            time_step = self._env.step(action)
            reward += time_step.reward or 0.0
            if time_step.last():
                break
        return self._add_pixel_observation(time_step._replace(reward=reward))

    def _add_pixel_observation(self, time_step):
        frame = self._env.physics.render(**self._render_kwargs)
        if self._distraction is not None:
            frame = self._distraction.apply(frame, self._env.physics)
        return time_step._replace(observation={self._observation_key: frame})


def make_dmc_base_env(
    task: str = "cartpole-swingup",
    seed: int = 0,
    *,
    action_repeat: int | None = None,
    image_size: int = 84,
    camera_id: int | None = None,
    render_quality: RenderQuality = "standard",
    distraction: FrameDistraction | None = None,
    device: torch.device | str = "cpu",
) -> DMControlWrapper:
    """The untransformed TorchRL env: HWC uint8 ``"pixels"`` rendered once per agent step."""
    domain, name = parse_task(task)
    spec = TASKS[task]
    action_repeat = spec["action_repeat"] if action_repeat is None else action_repeat
    if action_repeat < 1:
        raise ValueError(f"action_repeat must be >= 1, got {action_repeat}.")
    if render_quality not in ("standard", "fast"):
        raise ValueError(f"render_quality must be 'standard' or 'fast', got {render_quality!r}.")
    camera_id = spec.get("camera_id", 0) if camera_id is None else camera_id
    # dm_control's time limit counts physics steps: 1000 physics steps per episode whatever the repeat.
    if robot.is_robot_task(task):
        dm_env = robot.load(name, seed, episode_length=spec.get("episode_length", robot.EPISODE_LENGTH))
    else:
        dm_env = suite.load(domain, name, task_kwargs={"random": seed})
    if render_quality == "fast":
        set_fast_rendering(dm_env.physics)
    render_kwargs = {"height": image_size, "width": image_size, "camera_id": camera_id}
    wrapped = ActionRepeatPixels(dm_env, action_repeat, render_kwargs, distraction)
    env = DMControlWrapper(wrapped, device=device)
    env.set_seed(seed)
    return env


def make_env(
    task: str = "cartpole-swingup",
    seed: int = 0,
    *,
    frame_stack: int = 3,
    action_repeat: int | None = None,
    image_size: int = 84,
    camera_id: int | None = None,
    render_quality: RenderQuality = "standard",
    mask: Transform | Callable[[], Transform] | None = None,
    distraction: FrameDistraction | Callable[[], FrameDistraction] | None = None,
    num_envs: int = 1,
    device: torch.device | str = "cpu",
    mode: str = "train",
    video_dir: str | None = None,
    color_file: str | None = None,
) -> EnvBase:
    """A pixel DMControl env with DMControl-GB's defaults, as a TorchRL env.

    Args:
        task: ``"domain-task"``, one of :data:`TASKS`.
        seed: seed of the task's random state (initial states); a ``ParallelEnv`` seeds worker ``i`` with
            ``seed + i``.
        frame_stack: number of stacked frames (``CatFrames`` on dim -3).
        action_repeat: physics steps per agent step; ``None`` takes the task's DMControl-GB value.
        image_size: rendered height and width (rendered at that size, never resized).
        camera_id: MuJoCo camera; ``None`` takes the task's default (0 for most tasks).
        render_quality: ``"standard"`` is dm_control's look (the benchmark's); ``"fast"`` turns off
            shadows, reflections and anti-aliasing: several times faster in software rendering, but not
            comparable with published numbers.
        mask: a transform (or a factory of one, for ``ParallelEnv`` workers) that writes a per-frame mask
            key from the CHW ``"pixels"``; its out_keys are stacked by ``CatFrames`` like the pixels.
        distraction: a colour/video distraction plugged into the renderer (see :class:`FrameDistraction`),
            or a factory of one.
        num_envs: ``> 1`` returns a :class:`~torchrl.envs.ParallelEnv` of that many workers, each with its
            own transforms (and its own mask model).
        device: device of the env's outputs.
        mode: the benchmark look, one of :data:`~torchrl_pqda.envs.distractions.MODES`: ``"train"`` (default),
            DMControl-GB's ``color_easy``, ``color_hard``, ``video_easy``, ``video_hard``, or the CVDMC grid
            ``cvdmc_{color_easy,color_hard}_{video_easy,video_hard}``; seeded with the env's seed (see
            :mod:`torchrl_pqda.envs.distractions`). Not combinable with ``distraction``.
        video_dir: video source of the video modes: a folder of ``video{i}.mp4`` clips (DMC-GB's layout) or a
            DAVIS-style folder of frame folders; ``None`` is the embedded default (moving photo crops).
        color_file: DMC-GB's exact colour sets (``color_easy.pt`` / ``color_hard.pt``) for the colour modes;
            ``None`` draws from the seeded noise model.

    Returns:
        A ``TransformedEnv`` (or a ``ParallelEnv`` of them) with ``"pixels"`` uint8
        ``[3 * frame_stack, image_size, image_size]``, ``"episode_reward"`` and ``"step_count"``.

    Examples:
        >>> from torchrl_pqda.envs import make_env
        >>> env = make_env("cartpole-swingup", seed=0, render_quality="fast")
        >>> td = env.rollout(3)
        >>> td["pixels"].shape, td["pixels"].dtype
        (torch.Size([3, 9, 84, 84]), torch.uint8)
    """
    if frame_stack < 1:
        raise ValueError(f"frame_stack must be >= 1, got {frame_stack}.")
    parse_task(task)
    if robot.is_robot_task(task):  # the robot tasks' own looks (train, test1..test5): see envs/robot.py
        distraction = robot.look_distraction(mode, distraction)
    elif mode != "train":
        if distraction is not None:
            raise ValueError(f"Pass either mode={mode!r} or a distraction, not both (got {distraction!r}).")
        distraction = DistractionFactory(mode, video_dir=video_dir, color_file=color_file)  # validates inputs
    kwargs = {
        "task": task, "frame_stack": frame_stack, "action_repeat": action_repeat, "image_size": image_size,
        "camera_id": camera_id, "render_quality": render_quality, "mask": mask, "distraction": distraction,
        "device": device,
    }
    if num_envs > 1:
        for name in ("mask", "distraction"):
            if kwargs[name] is not None and not callable(kwargs[name]) or isinstance(kwargs[name], Transform):
                raise TypeError(
                    f"With num_envs={num_envs}, pass {name} as a factory (a callable returning a new one "
                    f"per worker), got {kwargs[name]!r}."
                )
        # worker i gets seed + i at construction too (a mode's distraction is seeded when it is built)
        env = ParallelEnv(
            num_envs, functools.partial(_make_single_env, **kwargs),
            create_env_kwargs=[{"seed": seed + i} for i in range(num_envs)],
        )
        env.set_seed(seed)
        return env
    return _make_single_env(seed=seed, **kwargs)


def _make_single_env(
    task: str,
    seed: int,
    frame_stack: int,
    action_repeat: int | None,
    image_size: int,
    camera_id: int | None,
    render_quality: RenderQuality,
    mask,
    distraction,
    device,
) -> TransformedEnv:
    if isinstance(distraction, DistractionFactory):
        distraction = distraction(seed)
    elif distraction is not None and not hasattr(distraction, "apply"):
        distraction = distraction()
    base = make_dmc_base_env(
        task, seed, action_repeat=action_repeat, image_size=image_size, camera_id=camera_id,
        render_quality=render_quality, distraction=distraction, device=device,
    )
    transforms: list[Transform] = [PermuteTransform((-1, -3, -2), in_keys=["pixels"])]  # HWC -> CHW
    stacked: Sequence = ["pixels"]
    if mask is not None:
        mask = mask if isinstance(mask, Transform) else mask()
        transforms.append(mask)
        stacked = ["pixels", *mask.out_keys]
    transforms += [
        DoubleToFloat(),  # dm_control's float64 action and reward specs -> float32 for the networks
        CatFrames(N=frame_stack, dim=-3, in_keys=list(stacked)),
        RewardSum(),
        StepCounter(),
    ]
    return TransformedEnv(base, Compose(*transforms))


def pixel_physics(env: EnvBase):
    """The MuJoCo physics behind a (transformed) env made by :func:`make_env`."""
    base = env.base_env if isinstance(env, TransformedEnv) else env
    return base._env.physics
