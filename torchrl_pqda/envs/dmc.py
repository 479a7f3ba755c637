"""Pixel DeepMind Control environments as TorchRL envs, with the DMControl-GB defaults.

``make_env`` returns a :class:`~torchrl.envs.TransformedEnv` whose ``"pixels"`` entry is a uint8
``[3 * frame_stack, 84, 84]`` stack of rendered frames. Action repeat happens inside the dm_control
environment (:class:`ActionRepeatPixels`), so a frame is rendered once per agent step, not once per
physics step as TorchRL's ``frame_skip`` on a pixel ``DMControlEnv`` would. The tasks are those of
:data:`~torchrl_pqda.envs.tasks.TASKS`; the looks (benchmark modes, robot test looks) those of
:data:`~torchrl_pqda.envs.looks.LOOKS`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Literal

import torch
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

from torchrl_pqda.envs.distraction import FrameDistraction
from torchrl_pqda.envs.looks import Look, get_look
from torchrl_pqda.envs.tasks import TASKS, load_task, parse_task, task_family

__all__ = ["ActionRepeatPixels", "make_dmc_base_env", "make_env", "pixel_physics", "set_fast_rendering"]

RenderQuality = Literal["standard", "fast"]


def set_fast_rendering(physics) -> None:
    """Turn off shadows, reflections and anti-aliasing: faster software rendering (how much depends on the scene;
    ``bench/robot_speed.py`` measures both qualities, ``results/bench/robot_speed.md``).

    Frames rendered this way are not comparable with published DMControl-GB numbers.
    """
    physics.model.light_castshadow[:] = 0
    physics.model.mat_reflectance[:] = 0
    physics.model.vis.quality.offsamples = 0


class ActionRepeatPixels(pixels.Wrapper):
    """dm_control environment with action repeat inside and one pixel render per agent step.

    Rewards of the repeated physics steps are summed; the episode ends when the inner env's time limit does.
    A subclass of dm_control's pixel wrapper (TorchRL's ``DMControlWrapper`` accepts only that or a bare
    control environment) that uses only its constructor: its own state is public, and TorchRL's wrapper forwards
    unknown attributes to it (``env.base_env.physics``, ``.render_kwargs``, ``.distraction``).

    Args:
        env: a dm_control control environment.
        action_repeat: physics steps per agent step.
        render_kwargs: ``physics.render`` arguments (``height``, ``width``, ``camera_id``).
        distraction: a :class:`~torchrl_pqda.envs.distraction.FrameDistraction` or ``None``.

    Attributes:
        inner: the wrapped control environment.
        render_kwargs: as given (what a second render of the same view, e.g. a segmentation, needs).
        distraction: as given.
    """

    def __init__(self, env, action_repeat: int, render_kwargs: dict, distraction: FrameDistraction | None = None):
        super().__init__(env, pixels_only=True, render_kwargs=render_kwargs)
        self.inner = env
        self.action_repeat = action_repeat
        self.render_kwargs = dict(render_kwargs)
        self.distraction = distraction

    def reset(self):
        time_step = self.inner.reset()
        if self.distraction is not None:
            self.distraction.reset(self.inner.physics)
        return self._with_frame(time_step)

    def step(self, action):
        reward = 0.0
        for _ in range(self.action_repeat):
            time_step = self.inner.step(action)
            reward += time_step.reward or 0.0
            if time_step.last():
                break
        return self._with_frame(time_step._replace(reward=reward))

    def _with_frame(self, time_step):
        before_render = getattr(self.distraction, "before_render", None)  # optional: a camera pose, say
        if before_render is not None:
            before_render(self.inner.physics)
        frame = self.inner.physics.render(**self.render_kwargs)
        if self.distraction is not None:
            frame = self.distraction.apply(frame, self.inner.physics)
        return time_step._replace(observation={"pixels": frame})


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
    """The untransformed TorchRL env: HWC uint8 ``"pixels"`` rendered once per agent step.

    Examples:
        >>> make_dmc_base_env("cartpole-swingup", render_quality="fast").reset()["pixels"].shape
        torch.Size([84, 84, 3])
    """
    parse_task(task)
    spec = TASKS[task]
    action_repeat = spec["action_repeat"] if action_repeat is None else action_repeat
    if action_repeat < 1:
        raise ValueError(f"action_repeat must be >= 1, got {action_repeat}.")
    if render_quality not in ("standard", "fast"):
        raise ValueError(f"render_quality must be 'standard' or 'fast', got {render_quality!r}.")
    camera_id = spec.get("camera_id", 0) if camera_id is None else camera_id
    dm_env = load_task(task, seed)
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
    look: str | Look = "train",
    frame_stack: int = 3,
    action_repeat: int | None = None,
    image_size: int = 84,
    camera_id: int | None = None,
    render_quality: RenderQuality = "standard",
    mask: Transform | Callable[[], Transform] | None = None,
    num_envs: int = 1,
    device: torch.device | str = "cpu",
) -> EnvBase:
    """A pixel DMControl env with DMControl-GB's defaults, as a TorchRL env.

    Args:
        task: ``"domain-task"``, one of :data:`~torchrl_pqda.envs.tasks.TASKS`.
        seed: seed of the task's random state (initial states) and of the look's draws; a ``ParallelEnv``
            seeds worker ``i`` with ``seed + i``.
        look: what the env looks like: a name of :data:`~torchrl_pqda.envs.looks.LOOKS` that the task's family
            takes (``"train"``, the default; DMControl-GB's ``color_easy``, ``color_hard``, ``video_easy``,
            ``video_hard`` and the CVDMC grid ``cvdmc_{color_easy,color_hard}_{video_easy,video_hard}`` for the
            suite tasks; ``test1`` .. ``test5`` for the robot tasks), or a
            :class:`~torchrl_pqda.envs.looks.Look`: one with data sources
            (``get_look("video_hard", video_dir=...)``, ``color_file=...``) or your own subclass.
        frame_stack: number of stacked frames (``CatFrames`` on dim -3).
        action_repeat: physics steps per agent step; ``None`` takes the task's DMControl-GB value.
        image_size: rendered height and width (rendered at that size, never resized).
        camera_id: MuJoCo camera; ``None`` takes the task's default (0 for most tasks).
        render_quality: ``"standard"`` is dm_control's look (the benchmark's); ``"fast"`` turns off
            shadows, reflections and anti-aliasing: several times faster in software rendering, but not
            comparable with published numbers.
        mask: a transform (or a factory of one, for ``ParallelEnv`` workers) that writes a per-frame mask
            key from the CHW ``"pixels"``; its out_keys are stacked by ``CatFrames`` like the pixels.
        num_envs: ``> 1`` returns a :class:`~torchrl.envs.ParallelEnv` of that many workers, each with its
            own transforms (and its own mask model).
        device: device of the env's outputs.

    Returns:
        A ``TransformedEnv`` (or a ``ParallelEnv`` of them) with ``"pixels"`` uint8
        ``[3 * frame_stack, image_size, image_size]``, ``"episode_reward"`` and ``"step_count"``.

    Raises:
        ValueError: an unknown task, a look the task does not take (the message lists the valid ones), or a bad
            size or setting.

    Examples:
        >>> from torchrl_pqda.envs import make_env
        >>> env = make_env("cartpole-swingup", seed=0, render_quality="fast")
        >>> td = env.rollout(3)
        >>> td["pixels"].shape, td["pixels"].dtype
        (torch.Size([3, 9, 84, 84]), torch.uint8)
    """
    if frame_stack < 1:
        raise ValueError(f"frame_stack must be >= 1, got {frame_stack}.")
    look = get_look(look, family=task_family(task))  # validates the task and the look before any worker starts
    kwargs = {
        "task": task, "look": look, "frame_stack": frame_stack, "action_repeat": action_repeat,
        "image_size": image_size, "camera_id": camera_id, "render_quality": render_quality, "mask": mask,
        "device": device,
    }
    if num_envs > 1:
        if mask is not None and not callable(mask) or isinstance(mask, Transform):
            raise TypeError(
                f"With num_envs={num_envs}, pass mask as a factory (a callable returning a new one per worker), "
                f"got {mask!r}."
            )
        # worker i gets seed + i at construction too (a look's distraction is seeded when it is built); the
        # workers share one clip walk (Look.for_workers)
        kwargs["look"] = look.for_workers(num_envs)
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
    look: Look,
    frame_stack: int,
    action_repeat: int | None,
    image_size: int,
    camera_id: int | None,
    render_quality: RenderQuality,
    mask,
    device,
) -> TransformedEnv:
    base = make_dmc_base_env(
        task, seed, action_repeat=action_repeat, image_size=image_size, camera_id=camera_id,
        render_quality=render_quality, distraction=look(seed), device=device,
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
    """The MuJoCo physics behind a (transformed) env made by :func:`make_env`.

    TorchRL's wrappers forward attributes they lack to the wrapped environment (documented on
    ``torchrl.envs.common._EnvWrapper``), and dm_control's pixel wrapper to its control environment.

    Examples:
        >>> env = make_env("cartpole-swingup", render_quality="fast")
        >>> type(pixel_physics(env)).__name__
        'Physics'
    """
    base = env.base_env if isinstance(env, TransformedEnv) else env
    return base.physics
