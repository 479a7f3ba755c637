"""Per-env distractions: what a look does to one env's model and frames, episode by episode.

A distraction is a :class:`FrameDistraction`: :class:`~torchrl_pqda.envs.dmc.ActionRepeatPixels` calls
``reset(physics)`` after each physics reset, before the episode's first frame, and ``apply(frame, physics)`` on
every rendered ``[H, W, 3]`` uint8 frame. A look (:mod:`torchrl_pqda.envs.looks`) builds one per env seed.

- :class:`VisualDistraction`: DMC-GB's colour and video modes and the CVDMC grid (colours drawn per episode,
  video composited through the green screen).
- :class:`StaticColors`: a fixed colour set written once (the robot tasks' test looks).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np

from torchrl_pqda.envs.chroma_key import GREEN, green_screen_mask, is_keyable
from torchrl_pqda.envs.color_sets import NOISE_STD, load_color_file, sample_noise_colors
from torchrl_pqda.envs.recolor import ColorScheme, ModelColors
from torchrl_pqda.media import VideoClips

__all__ = ["FrameDistraction", "LookSettings", "StaticColors", "VisualDistraction"]


class FrameDistraction(Protocol):
    """What a visual distraction plugs into :class:`~torchrl_pqda.envs.dmc.ActionRepeatPixels`.

    ``reset`` runs after each physics reset and before the first frame of the episode is rendered (a colour
    look recolours the model there); ``apply`` receives every rendered ``[H, W, 3]`` uint8 frame and returns
    the frame the agent sees (a video look composites its background there). A distraction may also define
    ``before_render(physics)``, called before every frame is rendered (``distracting_cs`` poses its camera there).
    """

    def reset(self, physics) -> None: ...

    def apply(self, frame: np.ndarray, physics) -> np.ndarray: ...


class LookSettings(Protocol):
    """What :class:`VisualDistraction` reads of a look (:class:`~torchrl_pqda.envs.looks.BenchmarkLook` has it
    all): its name, colour and video levels, where colours go, its sources and its clip walk."""

    name: str
    color: str | None
    video: str | None
    agent_only: bool
    color_file: object
    video_dir: object
    clip_stride: int
    scheme: ColorScheme


class _PerPhysicsColors:
    """A :class:`ModelColors` for the physics of the current call, rebuilt when the physics changes."""

    def __init__(self, scheme: ColorScheme) -> None:
        self.scheme = scheme
        self._colors: ModelColors | None = None
        self._physics_id: int | None = None

    def set(self, physics, colors: Mapping) -> None:
        if self._colors is None or self._physics_id != id(physics):
            self._colors = ModelColors(physics, self.scheme)
            self._physics_id = id(physics)
        self._colors.set(colors)


class VisualDistraction:
    """One env's distraction for a DMC-GB or CVDMC look: colours set in :meth:`reset`, video composited in
    :meth:`apply`.

    Colours: one ``np.random.RandomState(seed)`` (as DMC-GB's colour wrapper), one draw per episode. With a
    colour file the set is ``sets[randint(len(sets))]``, DMC-GB's draw; without, the noise model of
    :func:`~torchrl_pqda.envs.color_sets.sample_noise_colors`.

    Videos: the clips are walked in order, as DMC-GB's video wrapper does, so ``N`` episodes show each of ``N``
    clips once: episode ``e`` (from 0) shows clip ``(seed + e * look.clip_stride) % num_clips``. The start is
    the seed (DMC-GB starts every seed at its second clip, ``video1``); ``clip_stride`` is the number of envs
    evaluated side by side (:func:`~torchrl_pqda.envs.make_env` seeds worker ``i`` with ``seed + i`` and sets
    it), so they share the walk instead of repeating it. A still-image source draws its crop's path per episode
    from its own ``RandomState``, apart from the colours' (DMC-GB's colour draws stay exactly its own).

    An episode is what follows a reset and takes at least one step: a reset that follows a reset with no step
    between them (``set_seed`` resets every env once at construction) keeps the episode's colours and clip, so
    the first episode run gets the first draw and the first clip.

    In the CVDMC looks the colour is put on the agent only and a drawn agent colour that the green screen
    would key out (a green agent; the paper does not say what to do) is drawn again, so the agent is never
    replaced by the video.

    Args:
        look: the :class:`~torchrl_pqda.envs.looks.BenchmarkLook` (its colour and video levels, its sources).
        seed: seed of colour and video draws (make_env passes the env's seed).

    Attributes:
        episode: episodes begun (the current one's index, from 0; ``-1`` before the first reset).
        episode_colors: the colour set written at the last reset.
        clip_index: the clip of the current episode (video looks).
        clip_state: the clip's per-episode state (:meth:`~torchrl_pqda.media.VideoClips.start`).

    Examples:
        >>> from torchrl_pqda.envs import LOOKS, make_env
        >>> LOOKS["color_hard"](seed=1)
        VisualDistraction(mode='color_hard', seed=1, colors=noise)
        >>> env = make_env("cartpole-swingup", seed=0, render_quality="fast", look="color_hard")
        >>> env.rollout(2)["pixels"].shape
        torch.Size([2, 9, 84, 84])
        >>> walk = LOOKS["video_hard"](seed=3)  # 5 embedded clips: episodes show clips 3, 4, 0, 1, 2
        >>> walk.clips.num_clips, [walk.clip_for(e) for e in range(5)]
        (5, [3, 4, 0, 1, 2])
    """

    def __init__(self, look: LookSettings, seed: int = 0) -> None:
        self.mode = look.name
        self.color_mode, self.video_mode, self.agent_only = look.color, look.video, look.agent_only
        self.seed = seed
        self.rng = np.random.RandomState(seed)
        self.color_sets = None
        if self.color_mode is not None and look.color_file is not None:
            self.color_sets = load_color_file(look.color_file)
        self.clips = VideoClips(look.video_dir) if self.video_mode is not None else None
        self.clip_stride = look.clip_stride
        self.video_rng = np.random.RandomState((seed, 1))  # crop paths of a still source, apart from the colours
        self._colors = _PerPhysicsColors(look.scheme)
        self.episode = -1
        self.episode_colors: dict | None = None
        self.clip_index: int | None = None
        self.clip_state: dict | None = None
        self._t = 0

    def clip_for(self, episode: int) -> int:
        """The clip episode ``episode`` (from 0) shows."""
        return (self.seed + episode * self.clip_stride) % self.clips.num_clips

    def _draw_colors(self) -> dict:
        for _ in range(100):
            if self.color_sets is not None:
                # DMC-GB: ``self._colors[self._random_state.randint(len(self._colors))]``
                c = dict(self.color_sets[self.rng.randint(len(self.color_sets))])
            else:
                c = sample_noise_colors(self.rng, NOISE_STD[self.color_mode])
            if not (self.agent_only and is_keyable(c["self_rgb"])):
                return c
        return c  # pragma: no cover - 100 green draws in a row

    def reset(self, physics) -> None:
        """New colours / clip for a new episode (the model is recoloured in place); a reset with no step since
        the last one keeps them."""
        if self.episode < 0 or self._t > 1:  # the reset frame is one apply; a step is the next
            self.episode += 1
            self._draw_episode()
        self._t = 0
        self._colors.set(physics, self.episode_colors)

    def _draw_episode(self) -> None:
        colors: dict = {}
        if self.color_mode is not None:
            drawn = self._draw_colors()
            colors.update({"self_rgb": drawn["self_rgb"]} if self.agent_only else drawn)
        if self.video_mode is not None:
            # DMC-GB's green screen: skybox green; video_hard also the floor grid (marks included)
            colors.update({k: GREEN for k in ("skybox_rgb", "skybox_rgb2", "skybox_markrgb")})
            if self.video_mode == "video_hard":
                colors.update({k: GREEN for k in ("grid_rgb1", "grid_rgb2", "grid_markrgb")})
            self.clip_index = self.clip_for(self.episode)
            self.clip_state = self.clips.start(self.clip_index, self.video_rng)
        self.episode_colors = colors

    def background(self, t: int, size: tuple[int, int]) -> np.ndarray:
        """Frame ``t`` of the episode's clip at ``size`` (uint8 ``[H, W, 3]``): what the green screen shows."""
        return self.clips.frame(self.clip_index, t, size, self.clip_state)

    def apply(self, frame: np.ndarray, physics) -> np.ndarray:
        """Composites the clip's current frame where the frame is green; one clip frame per call (agent step)."""
        if self.episode < 0:
            self.reset(physics)
        t, self._t = self._t, self._t + 1
        if self.video_mode is None:
            return frame
        mask = green_screen_mask(frame)
        return np.where(mask[..., None], self.background(t, frame.shape[:2]), frame)

    def __repr__(self) -> str:
        src = "" if self.clips is None else f", video={self.clips.kind}:{self.clips.num_clips}"
        colors = "" if self.color_mode is None else f", colors={'file' if self.color_sets else 'noise'}"
        return f"{type(self).__name__}(mode={self.mode!r}, seed={self.seed}{colors}{src})"


class StaticColors:
    """Writes one fixed colour set into each physics it sees (once: it never changes within an env); frames
    pass unchanged.

    Args:
        scheme: which model parts the keys write (for example the robot tasks'
            :data:`~torchrl_pqda.envs.robot.COLOR_SCHEME`).
        colors: colour key -> RGB in [0, 1].

    Examples:
        >>> from torchrl_pqda.envs import robot
        >>> env = robot.load("reach", seed=0)
        >>> look = StaticColors(robot.COLOR_SCHEME, dict.fromkeys(robot.COLOR_SCHEME.defaults, (0.5, 0.1, 0.1)))
        >>> look.reset(env.physics)
        >>> [round(float(c), 2) for c in env.physics.named.model.mat_rgba["table"]]
        [0.5, 0.1, 0.1, 1.0]
    """

    def __init__(self, scheme: ColorScheme, colors: Mapping) -> None:
        self.colors = dict(colors)
        self._colors = _PerPhysicsColors(scheme)

    def reset(self, physics) -> None:
        self._colors.set(physics, self.colors)  # a no-op after the first call on a physics: nothing changed

    def apply(self, frame: np.ndarray, physics) -> np.ndarray:
        return frame

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.colors!r})"
