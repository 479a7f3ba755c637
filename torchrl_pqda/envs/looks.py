"""The looks an env can take, in one registry: the default look, DMControl-GB's modes, the CVDMC grid, and the
robot tasks' test looks; with the grammar of the benchmark mode names.

A :class:`Look` is what :func:`~torchrl_pqda.envs.make_env`'s ``look`` argument resolves to: a picklable factory
of one :class:`~torchrl_pqda.envs.distraction.FrameDistraction` per env seed (``None``: the look the model is
built in), with the task family it applies to. :data:`LOOKS` maps every name to its look; :func:`get_look`
resolves a name (checked against a task family) and attaches data sources.

The names (Hansen & Wang, DMControl-GB; the paper's CVDMC, Figure 2; the paper's robot looks, Table 2):

- ``train``: the default look (no distraction), every task.
- ``color_easy`` / ``color_hard``: a new colour set per episode for the agent (``"self"`` material), the
  skybox and the floor grid, written into the MuJoCo model, not painted on pixels.
- ``video_easy`` / ``video_hard``: DMC-GB's green screen. The skybox (and for ``video_hard`` the floor grid) is
  painted green in the model, and pixels that the HSV key finds green are replaced by the current video frame;
  one video frame per agent step, a new clip per episode.
- ``cvdmc_{color_easy,color_hard}_{video_easy,video_hard}``: foreground and background varied independently:
  the agent's colour from the colour mode, the background from the video mode.
- ``test1`` .. ``test5``: the robot tasks' skybox, floor and table recoloured (robot tasks only).
- ``distracting_cs_<intensity>``: DMC-GB's Distracting Control Suite (camera, colours, background) at its
  intensities (:mod:`~torchrl_pqda.envs.distracting_cs`).

Sources of colours: the seeded noise model (default) or DMC-GB's exact sets (``color_file``, a
``color_easy.pt`` / ``color_hard.pt``). Sources of video: a folder of videos (DMC-GB's ``video{i}.mp4``; each
video level takes its own, as DMC-GB's ``video_easy/`` and ``video_hard/``), a DAVIS-style folder of frame
folders, or (no folder) the embedded default: slowly moving crops over the real photographs that scikit-image
ships and that no embedded training source uses (:data:`~torchrl_pqda.media.SKIMAGE_TEST_PHOTOS`). Clips are
walked in order, one per episode (:class:`~torchrl_pqda.envs.distraction.VisualDistraction`).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from typing import Literal

from torchrl_pqda.envs import robot
from torchrl_pqda.envs.color_sets import load_color_file
from torchrl_pqda.envs.distracting_cs import DCS_MODES, DistractingCS
from torchrl_pqda.envs.distraction import FrameDistraction, StaticColors, VisualDistraction
from torchrl_pqda.envs.recolor import DMC_SCHEME, ColorScheme
from torchrl_pqda.media import FrameSource, VideoClips

__all__ = [
    "COLOR_MODES",
    "CVDMC_MODES",
    "DCS_MODES",
    "DMCGB_MODES",
    "GROUPS",
    "LOOKS",
    "MODES",
    "ROBOT_LOOKS",
    "VIDEO_MODES",
    "BenchmarkLook",
    "DistractingCSLook",
    "Look",
    "RobotLook",
    "get_look",
    "looks_for",
    "modes_from_arg",
    "parse_mode",
]

Family = Literal["dmc", "robot"]
Mode = Literal[
    "train",
    "color_easy",
    "color_hard",
    "video_easy",
    "video_hard",
    "cvdmc_color_easy_video_easy",
    "cvdmc_color_easy_video_hard",
    "cvdmc_color_hard_video_easy",
    "cvdmc_color_hard_video_hard",
]
COLOR_MODES = ("color_easy", "color_hard")
VIDEO_MODES = ("video_easy", "video_hard")
DMCGB_MODES = ("color_easy", "color_hard", "video_easy", "video_hard")
CVDMC_MODES = tuple(f"cvdmc_{c}_{v}" for c in COLOR_MODES for v in VIDEO_MODES)
#: The looks of the dm_control suite tasks: ``train``, DMC-GB's four modes, the CVDMC grid.
MODES: tuple[str, ...] = ("train", *DMCGB_MODES, *CVDMC_MODES)
#: The looks of the robot tasks: ``train`` and the paper's five test looks.
ROBOT_LOOKS: tuple[str, ...] = tuple(robot.LOOK_COLORS)


def parse_mode(mode: str) -> tuple[str | None, str | None, bool]:
    """Splits a benchmark mode into ``(colour mode or None, video mode or None, colour on the agent only)``.

    Raises:
        ValueError: not one of :data:`MODES` (the message lists them).

    Examples:
        >>> parse_mode("cvdmc_color_hard_video_easy")
        ('color_hard', 'video_easy', True)
        >>> parse_mode("video_hard")
        (None, 'video_hard', False)
    """
    if mode not in MODES:
        raise ValueError(f"Unknown mode {mode!r}; valid modes: {list(MODES)}.")
    if mode == "train":
        return None, None, False
    if mode in COLOR_MODES:
        return mode, None, False
    if mode in VIDEO_MODES:
        return None, mode, False
    color, video = mode[len("cvdmc_"):].rsplit("_video_", 1)
    return color, f"video_{video}", True


# --------------------------------------------------------------------------------------------------- looks
@dataclasses.dataclass(frozen=True)
class Look:
    """A named look: a picklable factory of one env's distraction per seed. This base is the model's own look.

    Subclass it (frozen dataclass, ``__call__(seed)``) to plug a custom distraction into ``make_env``.

    Args:
        name: the look's name (a key of :data:`LOOKS` for the registered ones).
        family: the task family it applies to (``"dmc"``, ``"robot"``), ``None`` for every task.

    Examples:
        >>> LOOKS["train"](seed=0) is None
        True
    """

    name: str
    family: Family | None = None

    def __call__(self, seed: int = 0) -> FrameDistraction | None:
        return None

    def with_sources(self, video_dir: str | os.PathLike | None = None,
                     color_file: str | os.PathLike | None = None) -> Look:
        """This look with the data sources it uses (see :class:`BenchmarkLook`); one that uses none is returned as is."""
        return self

    def for_workers(self, num_envs: int) -> Look:
        """This look for one of ``num_envs`` envs run side by side (seeded ``seed`` .. ``seed + num_envs - 1``):
        a look that walks a list per episode (:class:`BenchmarkLook`'s clips) strides by ``num_envs``, so the
        envs share one walk. One that walks nothing is returned as is."""
        return self


@dataclasses.dataclass(frozen=True)
class BenchmarkLook(Look):
    """A DMControl-GB mode or a CVDMC cell (dm_control suite tasks), with its colour and video sources.

    Construction validates the name, the colour file and the video source (so a bad argument fails before any
    ``ParallelEnv`` worker starts); calling it with a seed builds that env's
    :class:`~torchrl_pqda.envs.distraction.VisualDistraction`.

    Args:
        name: one of :data:`DMCGB_MODES` or :data:`CVDMC_MODES`.
        video_dir: video source of a video level (see :class:`~torchrl_pqda.media.VideoClips`); ``None`` is the
            embedded default.
        color_file: DMC-GB's ``color_easy.pt`` / ``color_hard.pt`` for a colour level; ``None`` draws from the
            seeded noise model.
        clip_stride: clips walked per episode (the number of envs sharing the walk: :meth:`for_workers`); the
            env seeded ``s`` shows clip ``(s + e * clip_stride) % num_clips`` in its episode ``e``
            (:class:`~torchrl_pqda.envs.distraction.VisualDistraction`).

    Raises:
        ValueError: an unknown mode, a source the mode does not use, or a source that does not load.

    Examples:
        >>> look = BenchmarkLook("cvdmc_color_easy_video_hard")
        >>> look.color, look.video, look.agent_only
        ('color_easy', 'video_hard', True)
        >>> look(3)
        VisualDistraction(mode='cvdmc_color_easy_video_hard', seed=3, colors=noise, video=images:5)
        >>> look.video_frames.describe()  # no video folder: the held-out photographs
        '5 scikit-image photographs (chelsea, coffee, gravel, retina, rocket)'
    """

    family: Family | None = "dmc"
    video_dir: str | os.PathLike | None = None
    color_file: str | os.PathLike | None = None
    clip_stride: int = 1

    def __post_init__(self) -> None:
        if not isinstance(self.clip_stride, int) or self.clip_stride < 1:
            raise ValueError(f"clip_stride must be an int >= 1, got {self.clip_stride!r}")
        color, video, _ = parse_mode(self.name)
        if color is None and video is None:
            raise ValueError(f"mode {self.name!r} has no distraction; use the look 'train'")
        if self.family != "dmc":
            raise ValueError(f"benchmark looks are for dm_control suite tasks (family 'dmc'), got {self.family!r}")
        if self.video_dir is not None:
            if video is None:
                raise ValueError(f"mode {self.name!r} shows no video, got video_dir={self.video_dir!r}")
            VideoClips(self.video_dir)
        if self.color_file is not None:
            if color is None:
                raise ValueError(f"mode {self.name!r} draws no colours, got color_file={self.color_file!r}")
            load_color_file(self.color_file)

    @property
    def color(self) -> str | None:
        """The colour level (``"color_easy"``, ``"color_hard"``) or ``None``."""
        return parse_mode(self.name)[0]

    @property
    def video(self) -> str | None:
        """The video level (``"video_easy"``, ``"video_hard"``) or ``None``."""
        return parse_mode(self.name)[1]

    @property
    def agent_only(self) -> bool:
        """Whether the colour goes on the agent only (the CVDMC grid)."""
        return parse_mode(self.name)[2]

    @property
    def video_frames(self) -> FrameSource | None:
        """The files the video level shows (``None`` without one): ``video_dir``'s clips, or the embedded
        default's held-out photographs."""
        if self.video is None:
            return None
        return FrameSource.clips(self.video_dir) if self.video_dir is not None else VideoClips(None).source

    @property
    def scheme(self) -> ColorScheme:
        """The model parts its colours write: dm_control suite's :data:`~torchrl_pqda.envs.recolor.DMC_SCHEME`."""
        return DMC_SCHEME

    def __call__(self, seed: int = 0) -> VisualDistraction:
        return VisualDistraction(self, seed)

    def with_sources(self, video_dir: str | os.PathLike | None = None,
                     color_file: str | os.PathLike | None = None) -> BenchmarkLook:
        """This look with the sources it uses: ``video_dir`` for a video level, ``color_file`` for a colour level."""
        return dataclasses.replace(self, video_dir=video_dir if self.video else None,
                                   color_file=color_file if self.color else None)

    def for_workers(self, num_envs: int) -> BenchmarkLook:
        """This look with ``clip_stride=num_envs`` (see :meth:`Look.for_workers`)."""
        return self if self.video is None else dataclasses.replace(self, clip_stride=num_envs)


@dataclasses.dataclass(frozen=True)
class RobotLook(Look):
    """A robot task's test look: skybox, floor and table in one colour (robot, peg, box, target unchanged).

    Args:
        name: one of :data:`ROBOT_LOOKS` other than ``train``.

    Examples:
        >>> LOOKS["test3"].rgb
        (0.5, 0.1, 0.1)
    """

    family: Family | None = "robot"

    def __post_init__(self) -> None:
        if self.name not in robot.LOOK_COLORS or self.name == "train":
            raise ValueError(f"Unknown robot look {self.name!r}; valid: {[n for n in ROBOT_LOOKS if n != 'train']}.")

    @property
    def rgb(self) -> tuple[float, float, float]:
        """The look's colour (:data:`~torchrl_pqda.envs.robot.LOOK_COLORS`)."""
        return robot.LOOK_COLORS[self.name]

    def __call__(self, seed: int = 0) -> StaticColors:
        return StaticColors(robot.COLOR_SCHEME, dict.fromkeys(robot.COLOR_SCHEME.defaults, self.rgb))


@dataclasses.dataclass(frozen=True)
class DistractingCSLook(Look):
    """A ``distracting_cs_<intensity>`` look (:data:`DCS_MODES`): each env's
    :class:`~torchrl_pqda.envs.distracting_cs.DistractingCS`, its backgrounds from ``video_dir`` (DAVIS 2017's
    ``JPEGImages/480p`` or any clip folder; ``None``: the embedded default's held-out photographs).

    Examples:
        >>> look = LOOKS["distracting_cs_0.2"]
        >>> look.intensity, look.video
        (0.2, 'distracting_cs')
    """

    family: Family | None = "dmc"
    video_dir: str | os.PathLike | None = None

    def __post_init__(self) -> None:
        if self.name not in DCS_MODES:
            raise ValueError(f"Unknown distracting_cs look {self.name!r}; valid: {list(DCS_MODES)}")
        if self.video_dir is not None:
            VideoClips(self.video_dir)

    @property
    def intensity(self) -> float:
        return float(self.name.removeprefix("distracting_cs_"))

    @property
    def video(self) -> str:
        """Where its clips come from: the :class:`~torchrl_pqda.evaluation.EvalSources` field of that name."""
        return "distracting_cs"

    @property
    def video_frames(self) -> FrameSource:
        return FrameSource.clips(self.video_dir) if self.video_dir is not None else VideoClips(None).source

    def __call__(self, seed: int = 0) -> DistractingCS:
        return DistractingCS(self.intensity, VideoClips(self.video_dir, max_cached=2, max_frames=100), seed)

    def with_sources(self, video_dir=None, color_file=None) -> DistractingCSLook:
        return dataclasses.replace(self, video_dir=video_dir)  # its colours are drawn around the model's own


# ------------------------------------------------------------------------------------------------ registry
#: Every registered look by name.
LOOKS: dict[str, Look] = {
    "train": Look("train"),
    **{name: BenchmarkLook(name) for name in (*DMCGB_MODES, *CVDMC_MODES)},
    **{name: RobotLook(name) for name in ROBOT_LOOKS if name != "train"},
    **{name: DistractingCSLook(name) for name in DCS_MODES},
}
#: Names that :func:`modes_from_arg` expands.
GROUPS: dict[str, tuple[str, ...]] = {"dmcgb": DMCGB_MODES, "cvdmc": CVDMC_MODES, "all": MODES, "robot": ROBOT_LOOKS,
                                      "distracting_cs": DCS_MODES}


def looks_for(family: Family | None = None) -> list[str]:
    """The registered look names a task family takes (every name for ``None``).

    Examples:
        >>> looks_for("robot")
        ['train', 'test1', 'test2', 'test3', 'test4', 'test5']
    """
    return [name for name, look in LOOKS.items() if family is None or look.family in (None, family)]


def get_look(
    look: str | Look,
    *,
    family: Family | None = None,
    video_dir: str | os.PathLike | None = None,
    color_file: str | os.PathLike | None = None,
) -> Look:
    """The look a name stands for (or ``look`` itself), checked against a task family, with data sources.

    Args:
        look: a name of :data:`LOOKS` or a :class:`Look`.
        family: the task family it must apply to (``None``: any).
        video_dir: video source of a look with a video level (see :class:`BenchmarkLook`); ignored by others.
        color_file: DMC-GB colour file of a look with a colour level; ignored by others.

    Raises:
        ValueError: an unknown name or a look of another family (the message lists the valid names).
        TypeError: ``look`` is neither a name nor a :class:`Look`.

    Examples:
        >>> get_look("video_hard", video_dir=None)
        BenchmarkLook(name='video_hard', family='dmc', video_dir=None, color_file=None, clip_stride=1)
        >>> get_look("test2", family="dmc")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: Unknown mode 'test2' for dmc tasks; valid modes: ['train', 'color_easy', ...
    """
    if isinstance(look, str):
        valid = looks_for(family)
        if look not in valid:
            where = f" for {family} tasks" if family else ""
            raise ValueError(f"Unknown mode {look!r}{where}; valid modes: {valid}.")
        look = LOOKS[look]
    elif not isinstance(look, Look):
        raise TypeError(f"look must be a look name (see LOOKS) or a Look, got {look!r}")
    elif family is not None and look.family not in (None, family):
        raise ValueError(f"look {look.name!r} is for {look.family} tasks, not {family} tasks; valid modes: "
                         f"{looks_for(family)}.")
    if video_dir is not None or color_file is not None:
        look = look.with_sources(video_dir=video_dir, color_file=color_file)
    return look


def modes_from_arg(modes: str | Sequence[str]) -> list[str]:
    """Expands a comma-separated list of look names; the :data:`GROUPS` names (``"dmcgb"``, ``"cvdmc"``,
    ``"all"``, ``"robot"``) stand for their looks.

    Raises:
        ValueError: an unknown name (the message lists the valid ones).

    Examples:
        >>> modes_from_arg("train,cvdmc")[:2]
        ['train', 'cvdmc_color_easy_video_easy']
    """
    items = modes.split(",") if isinstance(modes, str) else list(modes)
    out: list[str] = []
    for m in (s.strip() for s in items):
        if not m:
            continue
        for x in GROUPS.get(m, (m,)):
            get_look(x)
            if x not in out:
                out.append(x)
    return out
