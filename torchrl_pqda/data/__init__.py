"""Data: the replay buffer factory and the background sources of the augmentations."""

from torchrl_pqda.data.backgrounds import (
    BackgroundSource,
    ImageFolderBackground,
    SkimageBackground,
    VideoFolderBackground,
    default_background,
    make_background,
)
from torchrl_pqda.data.replay import STORED_KEYS, make_replay_buffer, select_stored

__all__ = [
    "STORED_KEYS",
    "BackgroundSource",
    "ImageFolderBackground",
    "SkimageBackground",
    "VideoFolderBackground",
    "default_background",
    "make_background",
    "make_replay_buffer",
    "select_stored",
]
