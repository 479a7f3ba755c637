"""Where an evaluation's test data comes from, written into its results, and checked against what training used.

An evaluation result means what its table says only if the table says what the test modes showed, and if they
never showed what the agent trained on:

- :class:`EvalSources`: the clip set of each video level and the colour file of each colour level: DMControl-GB's
  data root (``video_easy/``, ``video_hard/``, ``color_easy.pt``, ``color_hard.pt``, as
  ``python -m torchrl_pqda.data.dmcgb fetch`` writes it), a folder per level, or the embedded defaults (the
  held-out scikit-image photographs, :data:`~torchrl_pqda.media.SKIMAGE_TEST_PHOTOS`; the seeded noise model).
  :meth:`EvalSources.describe` is the line each results table carries per mode.
- :func:`training_frames`: the files a training config's augmentation pastes as backgrounds.
- :func:`check_disjoint`: refuses an evaluation whose video source shares a file with a training source.
- :func:`sources_table`: the markdown table of the sources of a set of episode records.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from torchrl_pqda.data.backgrounds import background_frames
from torchrl_pqda.envs.color_sets import load_color_file
from torchrl_pqda.envs.looks import COLOR_MODES, LOOKS, VIDEO_MODES, Look
from torchrl_pqda.media import FrameSource, VideoClips

__all__ = ["DMCGB_CLIPS", "MIN_CLIPS", "EvalSources", "check_disjoint", "sources_table", "training_frames"]

#: How many clips DMControl-GB has per video level (``video_easy/video0-9``, ``video_hard/video0-99``).
DMCGB_CLIPS = {"video_easy": 10, "video_hard": 100}
#: The fewest clips a video level's mean should walk (or all of them, where it has fewer): a mean over a few
#: clips is a mean over those clips (one study read PQDA level with SAC on video_hard clips 0-4, far above on 5-14).
MIN_CLIPS = 30
#: The looks' clip sources: DMC-GB's two video levels and the ``distracting_cs`` backgrounds.
VIDEO_SOURCES = (*VIDEO_MODES, "distracting_cs")
#: The augmentations that pasted ``augment.background`` in configs from before ``augment.kinds``.
_LEGACY_BACKGROUND_AUGMENTS = ("fbda", "bg_only", "overlay")


@dataclasses.dataclass(frozen=True)
class EvalSources:
    """The test data of the benchmark modes: a clip folder per video level, a colour file per colour level.

    ``None`` is the embedded default: moving crops over the held-out scikit-image photographs (video), the
    seeded noise model (colour). Build one from DMC-GB's data root with :meth:`from_paths`.

    Args:
        video_easy: clip folder of ``video_easy`` (DMC-GB's ``video_easy/``; any folder of videos or of
            DAVIS-style frame folders).
        video_hard: clip folder of ``video_hard``.
        color_easy: DMC-GB's ``color_easy.pt``.
        color_hard: DMC-GB's ``color_hard.pt``.
        distracting_cs: clip folder of the ``distracting_cs`` backgrounds (DAVIS 2017's ``JPEGImages/480p``).

    Raises:
        FileNotFoundError: a folder or file that does not exist.
        ValueError: a folder with no clip in it (the message names it).

    Examples:
        >>> src = EvalSources()
        >>> src.describe("cvdmc_color_hard_video_easy")  # doctest: +NORMALIZE_WHITESPACE
        {'video_source': 'embedded: 5 scikit-image photographs (chelsea, coffee, gravel, retina, rocket)',
         'color_source': 'seeded noise model'}
        >>> src.look("video_hard")
        BenchmarkLook(name='video_hard', family='dmc', video_dir=None, color_file=None, clip_stride=1)
    """

    video_easy: str | os.PathLike | None = None
    video_hard: str | os.PathLike | None = None
    color_easy: str | os.PathLike | None = None
    color_hard: str | os.PathLike | None = None
    distracting_cs: str | os.PathLike | None = None

    def __post_init__(self) -> None:
        for level in VIDEO_SOURCES:
            if getattr(self, level) is not None:
                FrameSource.clips(getattr(self, level))  # a folder with clips, or a clear error now
        for level in COLOR_MODES:
            path = getattr(self, level)
            if path is not None and not Path(path).is_file():
                raise FileNotFoundError(f"{level} colour file {str(path)!r} does not exist (DMC-GB's {level}.pt)")

    @classmethod
    def from_paths(
        cls,
        dmcgb_root: str | os.PathLike | None = None,
        *,
        video_easy_dir: str | os.PathLike | None = None,
        video_hard_dir: str | os.PathLike | None = None,
        color_dir: str | os.PathLike | None = None,
        distracting_cs_dir: str | os.PathLike | None = None,
    ) -> EvalSources:
        """The sources of a DMC-GB data root, with a folder per part overriding the root's.

        Args:
            dmcgb_root: a folder with DMC-GB's ``video_easy/``, ``video_hard/``, ``color_easy.pt`` and
                ``color_hard.pt`` (every part not overridden must be there); ``None``: only the overrides, the
                embedded defaults elsewhere.
            video_easy_dir: clip folder of ``video_easy`` (instead of ``<root>/video_easy``).
            video_hard_dir: clip folder of ``video_hard`` (instead of ``<root>/video_hard``).
            color_dir: a folder with ``color_easy.pt`` and ``color_hard.pt`` (instead of the root).
            distracting_cs_dir: clip folder of the ``distracting_cs`` backgrounds (not part of DMC-GB's root).

        Raises:
            FileNotFoundError: the root, or a part of it that no override replaces, is missing (the message
                lists what is missing and how to fetch it).

        Examples:
            >>> EvalSources.from_paths(video_hard_dir=None) == EvalSources()
            True
        """
        root = None if dmcgb_root is None else Path(os.path.expanduser(str(dmcgb_root)))
        if root is not None and not root.is_dir():
            raise FileNotFoundError(f"DMC-GB data root {str(root)!r} does not exist or is not a directory")
        colors = Path(os.path.expanduser(str(color_dir))) if color_dir is not None else root
        if color_dir is not None and not colors.is_dir():
            raise FileNotFoundError(f"colour folder {str(colors)!r} does not exist or is not a directory")
        parts = {
            "video_easy": video_easy_dir if video_easy_dir is not None else root and root / "video_easy",
            "video_hard": video_hard_dir if video_hard_dir is not None else root and root / "video_hard",
            "color_easy": colors and colors / "color_easy.pt",
            "color_hard": colors and colors / "color_hard.pt",
            "distracting_cs": distracting_cs_dir,
        }
        missing = [str(p) for p in parts.values() if p is not None and not Path(p).exists()]
        if missing:
            raise FileNotFoundError(
                f"DMC-GB data incomplete, missing: {missing}. A DMC-GB data root holds video_easy/, video_hard/, "
                f"color_easy.pt and color_hard.pt (`make data` fetches them); or pass each folder on its own."
            )
        return cls(**{k: None if v is None else str(v) for k, v in parts.items()})

    def video_frames(self, level: str) -> FrameSource:
        """The files video level ``level`` shows: its folder's clips, or the held-out photographs."""
        if level not in VIDEO_SOURCES:
            raise ValueError(f"video level must be one of {VIDEO_SOURCES}, got {level!r}")
        folder = getattr(self, level)
        return VideoClips(None).source if folder is None else FrameSource.clips(folder)

    def look(self, mode: str | Look) -> Look:
        """The look of ``mode`` with these sources (a look without colour or video level is returned as is)."""
        look = LOOKS[mode] if isinstance(mode, str) else mode
        color, video = getattr(look, "color", None), getattr(look, "video", None)
        return look.with_sources(video_dir=None if video is None else getattr(self, video),
                                 color_file=None if color is None else getattr(self, color))

    def too_few_clips(self, modes: Iterable[str], episodes: int) -> list[str]:
        """One warning per video mode whose ``episodes`` (one clip each, walked in order) show fewer than
        :data:`MIN_CLIPS` of its clips (or fewer than all, where it has fewer).

        Examples:
            >>> EvalSources().too_few_clips(["train", "video_hard"], episodes=3)  # 5 embedded photographs
            ['video_hard: 3 episodes show 3 of its 5 clips (embedded photographs); walk at least 5 (--episodes 5)']
        """
        warnings = []
        for mode in modes:
            video = getattr(LOOKS.get(mode), "video", None)
            if video is None:
                continue
            have = len(self.video_frames(video))
            need = min(MIN_CLIPS, have)
            if episodes < need:
                where = "embedded photographs" if getattr(self, video) is None else getattr(self, video)
                warnings.append(f"{mode}: {episodes} episodes show {episodes} of its {have} clips ({where}); "
                                f"walk at least {need} (--episodes {need})")
        return warnings

    def describe(self, mode: str) -> dict[str, str]:
        """``{"video_source": ..., "color_source": ...}`` of ``mode``: one line each, ``""`` for a level the
        mode does not have (the columns :func:`~torchrl_pqda.evaluation.evaluate` writes in every record)."""
        look = LOOKS.get(mode)
        color, video = getattr(look, "color", None), getattr(look, "video", None)
        video_text = color_text = ""
        if video is not None:
            frames = self.video_frames(video)
            if getattr(self, video) is None:
                video_text = f"embedded: {frames.describe()}"
            else:
                video_text = frames.describe()
                if Path(frames.root).name == video and len(frames) != DMCGB_CLIPS.get(video, len(frames)):
                    video_text += f" (of DMC-GB's {DMCGB_CLIPS[video]})"
        if color is not None:
            path = getattr(self, color)
            color_text = "seeded noise model" if path is None else f"{path}: {len(load_color_file(path))} sets"
        return {"video_source": video_text, "color_source": color_text}


def training_frames(cfg: Mapping) -> dict[str, FrameSource]:
    """The files a training config's augmentation pastes as backgrounds, by config key (``{}`` for none).

    Reads the config as :mod:`torchrl_pqda.runner.factories` builds it: the ``background`` of the node
    ``augment.kinds[k]`` for each ``k`` of ``augment.kind`` (a name or a list; a ``_target_`` node is built to see
    its files). A config from before
    ``augment.kinds`` existed (an older checkpoint's) pasted ``augment.background`` in its ``fbda``, ``bg_only``
    and ``overlay`` kinds; a config without an ``augment`` section trained on no background.

    Examples:
        >>> training_frames({"augment": {"kind": "fbda", "background": "skimage",
        ...                              "kinds": {"fbda": {"background": "skimage"}}}})  # doctest: +ELLIPSIS
        {'augment.background': FrameSource(kind='images', ...)}
        >>> training_frames({"augment": {"kind": "conv", "kinds": {"conv": {"_target_": "RandomConv"}}}})
        {}
        >>> sorted(training_frames({"augment": {"kind": ["shifted", "overlay"], "background": "skimage",  # a list
        ...                                     "kinds": {"shifted": {}, "overlay": {"background": "skimage"}}}}))
        ['augment.background']
    """
    augment = cfg.get("augment") or {}
    kind = augment.get("kind", "none")
    kinds = [] if kind in (None, "none") else [kind] if isinstance(kind, str) else list(kind)  # a name or a list
    out = {}
    for kind in kinds:
        if augment.get("kinds") is None:
            spec = augment.get("background", "skimage") if kind in _LEGACY_BACKGROUND_AUGMENTS else None
        else:
            spec = (augment["kinds"].get(kind) or {}).get("background")
        name = "augment.background" if spec == augment.get("background") else f"augment.kinds.{kind}.background"
        if isinstance(spec, Mapping):  # a hydra _target_ node: build it to see which files it decoded
            from hydra.utils import instantiate

            spec = instantiate(spec)
        frames = background_frames(spec)
        if frames is not None:
            out[name] = frames
    return out


def check_disjoint(training: Mapping[str, FrameSource], sources: EvalSources, modes: Iterable[str]) -> None:
    """Refuses an evaluation whose video source is (or shares files with) a training background source.

    Args:
        training: training sources by name (:func:`training_frames`).
        sources: the evaluation's sources.
        modes: the modes evaluated (only their video levels are checked).

    Raises:
        ValueError: a video level of ``modes`` shows files a training source holds (the message names both
            sources and the shared files).

    Examples:
        >>> check_disjoint(training_frames({"augment": {"kind": "fbda", "background": "skimage"}}),
        ...                EvalSources(), ["video_easy", "cvdmc_color_hard_video_hard"])  # disjoint: no error
    """
    levels = sorted({getattr(LOOKS[m], "video", None) for m in modes if m in LOOKS} - {None})
    for level in levels:
        shown = sources.video_frames(level)
        for name, frames in training.items():
            shared = shown.shared_with(frames)
            if shared:
                names = ", ".join(p.name for p in shared[:5]) + (", ..." if len(shared) > 5 else "")
                raise ValueError(
                    f"{level} would be evaluated on training backgrounds: its source ({shown.describe()}) "
                    f"shares {len(shared)} of its {len(shown.files())} files with {name} ({frames.describe()}): "
                    f"{names}. Evaluate on clips the augmentation never saw (another {level} folder) or train "
                    f"on another background source."
                )


def sources_table(records: Sequence[Mapping]) -> str:
    """The markdown table of which source each mode of ``records`` used (``""`` when none records one), and how
    many distinct clips (or images) its episodes showed per checkpoint (``clip`` column; "–" in files written
    before it): a video mean over 5 of 50 clips is not the level's mean.

    Raises:
        ValueError: one mode's records name different sources (their returns cannot be averaged).

    Examples:
        >>> recs = [{"mode": "video_hard", "video_source": "v/: 50 videos", "color_source": "", "checkpoint": c,
        ...          "clip": (42 + e) % 50} for c in ("a.pt", "b.pt") for e in range(30)]
        >>> print(sources_table(recs))
        | mode | video source | colour source | clips shown |
        |---|---|---|---|
        | video_hard | v/: 50 videos | – | 30 |
    """
    seen: dict[str, set] = {}
    clips: dict[str, dict[str, set]] = {}  # mode -> checkpoint -> clips its episodes showed
    for r in records:
        if r.get("video_source") or r.get("color_source"):
            seen.setdefault(r["mode"], set()).add((r.get("video_source") or "", r.get("color_source") or ""))
        if r.get("clip") not in (None, ""):
            clips.setdefault(r["mode"], {}).setdefault(r.get("checkpoint", ""), set()).add(int(r["clip"]))
    clash = {m: sorted(s) for m, s in seen.items() if len(s) > 1}
    if clash:
        raise ValueError(f"episodes of one mode were evaluated on different sources: {clash}")

    def shown(mode: str) -> str:
        counts = sorted({len(c) for c in clips.get(mode, {}).values()})
        return "–" if not counts else str(counts[0]) if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"

    lines = ["| mode | video source | colour source | clips shown |", "|---|---|---|---|"]
    lines += [f"| {m} | {v or '–'} | {c or '–'} | {shown(m) if v else '–'} |"
              for m, ((v, c),) in ((m, tuple(s)) for m, s in seen.items())]
    return "\n".join(lines) if seen else ""
