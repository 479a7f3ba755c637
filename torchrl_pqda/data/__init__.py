"""Data: the replay buffer (each frame stored once) and the background sources of the augmentations."""

from torchrl_pqda.data.background_source import BackgroundSource
from torchrl_pqda.data.backgrounds import (
    ImageFolderBackground,
    SkimageBackground,
    VideoFolderBackground,
    default_background,
    make_background,
)
from torchrl_pqda.data.frame_stack_buffer import (
    FrameStackSampler,
    FrameStackStorage,
    FrameStackWriter,
)
from torchrl_pqda.data.prefetch import SeededPrefetcher, sampling_generators
from torchrl_pqda.data.replay import STORED_KEYS, make_replay_buffer, select_stored
from torchrl_pqda.data.streaming import StreamingImageBackground, StreamingVideoBackground

__all__ = [
    "STORED_KEYS",
    "BackgroundSource",
    "FrameStackSampler",
    "FrameStackStorage",
    "FrameStackWriter",
    "ImageFolderBackground",
    "SeededPrefetcher",
    "SkimageBackground",
    "StreamingImageBackground",
    "StreamingVideoBackground",
    "VideoFolderBackground",
    "default_background",
    "make_background",
    "make_replay_buffer",
    "sampling_generators",
    "select_stored",
]
