"""The background pool and its sampling contract, shared by every background source of the augmentations.

``source.sample(n, num_frames, size, generator=None, device=None) -> uint8 [n, num_frames, 3, H, W]``

- ``n`` samples, each with ``num_frames`` frames (one per stacked frame of an observation).
- How the background moves across a sample's ``num_frames`` frames is its ``motion`` (:data:`MOTIONS`):

  - ``"static"``: one image for all frames (an expanded view, no copy). A still background teaches an encoder
    "what does not move across the stack is background", which a test video breaks.
  - ``"per_frame"``: an independent image per frame (the paper's ``b_t`` per frame ``o_t``, eq. 3).
  - ``"pan"``: one image seen through a window that pans and zooms smoothly across the frames (a random start
    window, drift and zoom per sample), as a moving camera shows a scene.
  - ``"video"``: ``num_frames`` *consecutive* frames of one clip from a random start (a video background
    advances one frame per stacked frame, as in DMC-GB's video modes); needs a video source.

  ``motion=None`` is the source's own: ``"video"`` for a video source, ``"static"`` otherwise. A video source
  under another motion serves its frames as a pool of stills.
- ``size`` is ``(H, W)``; when it differs from the pool's ``size`` the drawn frames are resized (bilinear) on the
  fly, which costs time: build the source at the observation size.
- Random draws use ``generator`` (a CPU ``torch.Generator``; the transforms pass their own).

Sampling is an index gather on the pool: no decode. The sources that fill a pool from files are in
:mod:`torchrl_pqda.data.backgrounds`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, NamedTuple

import torch
import torch.nn.functional as F

from torchrl_pqda.media import as_size

__all__ = ["MOTIONS", "BackgroundDraw", "BackgroundSource", "Motion", "check_motion"]

Motion = Literal["static", "per_frame", "pan", "video"]
#: how a background moves across the stacked frames of one sample (see the module docstring)
MOTIONS: tuple[str, ...] = ("static", "per_frame", "pan", "video")

# pan: the window's side (a fraction of the image's) starts in PAN_SCALE and changes by a factor in PAN_ZOOM per
# frame; its centre drifts by up to PAN_DRIFT of the image's side per frame. Our choice: a drift of a few pixels
# per frame at 84 x 84, about what DMC-GB's video_hard clips show between two agent steps.
PAN_SCALE = (0.6, 1.0)
PAN_ZOOM = (0.95, 1.05)
PAN_DRIFT = 0.04


def check_motion(motion: str | None, owner: str = "motion") -> str | None:
    """``motion`` if it is ``None`` or one of :data:`MOTIONS`, else a ``ValueError`` naming it.

    Examples:
        >>> check_motion("per_frame")
        'per_frame'
    """
    if motion is not None and motion not in MOTIONS:
        raise ValueError(f"{owner}: motion must be one of {MOTIONS} or None (the source's own), got {motion!r}")
    return motion


class BackgroundDraw(NamedTuple):
    """One draw of backgrounds for ``n`` samples of ``T`` frames: what :meth:`BackgroundSource.take` gathers.

    Attributes:
        idx: pool indices, int64 ``[n, T]``.
        window: for ``"pan"``, the window of each frame in the image, float ``[n, T, 3]`` as ``(scale, x, y)``:
            its side as a fraction of the image's and its centre in ``[-1, 1]`` (``affine_grid``'s units);
            ``None`` otherwise (the whole image).
        pool: the pool ``idx`` indexes, when the source replaces its pool at each draw (a streamed folder);
            ``None``: the source's own.
    """

    idx: torch.Tensor
    window: torch.Tensor | None = None
    pool: torch.Tensor | None = None


class BackgroundSource:
    """A pool of uint8 background frames; see the module docstring for the :meth:`sample` contract.

    Subclasses fill ``self.pool`` (uint8 ``[N, 3, H, W]``) and, for videos, ``self.clip_starts`` /
    ``self.clip_lengths`` (int64 ``[num_clips]``: where each clip's frames lie in ``pool``). Without clips every
    pool entry is a still image.

    Args:
        pool: uint8 ``[N, 3, H, W]``.
        clip_lengths: for a video pool, the number of consecutive frames of each clip (summing to ``N``).

    Examples:
        >>> import torch
        >>> src = BackgroundSource(torch.zeros(4, 3, 8, 8, dtype=torch.uint8))
        >>> src.sample(2, num_frames=3, size=8).shape
        torch.Size([2, 3, 3, 8, 8])
    """

    def __init__(self, pool: torch.Tensor, clip_lengths: Sequence[int] | None = None) -> None:
        if not isinstance(pool, torch.Tensor) or pool.dtype != torch.uint8 or pool.ndim != 4 or pool.shape[1] != 3:
            desc = (pool.dtype, tuple(pool.shape)) if isinstance(pool, torch.Tensor) else type(pool).__name__
            raise ValueError(f"background pool must be a uint8 tensor [N, 3, H, W], got {desc}")
        if pool.shape[0] == 0:
            raise ValueError("background pool is empty")
        self.pool = pool.contiguous()
        if clip_lengths is not None:
            lengths = torch.as_tensor(list(clip_lengths), dtype=torch.int64)
            if lengths.sum().item() != pool.shape[0] or (lengths <= 0).any():
                raise ValueError(f"clip_lengths {lengths.tolist()} must be > 0 and sum to the pool size {pool.shape[0]}")
            self.clip_lengths = lengths
            self.clip_starts = torch.cumsum(lengths, 0) - lengths
        else:
            self.clip_lengths = None
            self.clip_starts = None

    @property
    def size(self) -> tuple[int, int]:
        """``(H, W)`` of the pool."""
        return tuple(self.pool.shape[-2:])  # type: ignore[return-value]

    @property
    def is_video(self) -> bool:
        """Whether consecutive frames of a sample come from consecutive video frames."""
        return self.clip_lengths is not None

    def __len__(self) -> int:
        return self.pool.shape[0]

    def to(self, device: torch.device | str) -> BackgroundSource:
        """Moves the pool to ``device`` (so sampling on a GPU batch needs no host-to-device copy). In place."""
        self.pool = self.pool.to(device)
        return self

    def draw(
        self, n: int, num_frames: int, generator: torch.Generator | None = None, motion: Motion | None = None
    ) -> BackgroundDraw:
        """The random part of :meth:`sample`: which frames (and, for ``"pan"``, which windows) ``n`` samples get.

        Args:
            n: number of samples.
            num_frames: frames per sample.
            generator: CPU ``torch.Generator`` for the draw.
            motion: one of :data:`MOTIONS`, or ``None`` for the source's own (see the module docstring).

        Raises:
            ValueError: an unknown ``motion``, or ``"video"`` on a source of still images.
        """
        motion = check_motion(motion, type(self).__name__)
        if motion is None:
            motion = "video" if self.is_video else "static"
        if motion == "video":
            if not self.is_video:
                raise ValueError(
                    f"motion='video' needs a video source (a folder of clips or a video file), got {self!r}; "
                    "use 'per_frame' or 'pan' to move still images"
                )
            return BackgroundDraw(self._clip_indices(n, num_frames, generator))
        if motion == "per_frame":
            return BackgroundDraw(torch.randint(0, len(self), (n, num_frames), generator=generator))
        idx = torch.randint(0, len(self), (n,), generator=generator)[:, None].expand(n, num_frames)
        if motion == "static":
            return BackgroundDraw(idx)
        return BackgroundDraw(idx, _pan_windows(n, num_frames, generator))

    def sample_indices(
        self, n: int, num_frames: int, generator: torch.Generator | None = None, motion: Motion | None = None
    ) -> torch.Tensor:
        """Pool indices ``[n, num_frames]`` (int64, CPU) of :meth:`draw` (a ``"pan"`` draw's window aside)."""
        return self.draw(n, num_frames, generator, motion).idx

    def _clip_indices(self, n: int, num_frames: int, generator: torch.Generator | None) -> torch.Tensor:
        clip = torch.randint(0, len(self.clip_lengths), (n,), generator=generator)
        length = self.clip_lengths[clip]
        # a random start with room for num_frames consecutive frames (wrapping only for clips shorter than that)
        room = (length - num_frames + 1).clamp(min=1)
        start = (torch.rand(n, generator=generator) * room).long()
        offs = (start[:, None] + torch.arange(num_frames)[None, :]) % length[:, None]
        return self.clip_starts[clip][:, None] + offs

    def sample(
        self,
        n: int,
        num_frames: int = 1,
        size: int | Sequence[int] | None = None,
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
        motion: Motion | None = None,
    ) -> torch.Tensor:
        """Draws ``n`` backgrounds of ``num_frames`` frames: uint8 ``[n, num_frames, 3, H, W]``.

        Args:
            n: number of samples.
            num_frames: frames per sample (the observation's frame stack).
            size: ``(H, W)``; ``None`` is the pool's size (no resize).
            generator: CPU ``torch.Generator`` for the draw.
            device: device of the result; ``None`` is the pool's.
            motion: how the background moves across the frames (:data:`MOTIONS`; ``None``: the source's own).
        """
        return self.take(self.draw(n, num_frames, generator, motion), size, device)

    def take(
        self,
        draw: BackgroundDraw | torch.Tensor,
        size: int | Sequence[int] | None = None,
        device: torch.device | str | None = None,
    ) -> torch.Tensor:
        """The frames of ``draw`` (from :meth:`draw`, or bare indices ``[n, T]``): uint8 ``[n, T, 3, H, W]``.

        Splitting :meth:`sample` into a (locked, cheap) draw and this gather lets a transform shared by
        prefetch threads hold its generator lock only for the draw.
        """
        if not isinstance(draw, BackgroundDraw):
            draw = BackgroundDraw(draw)
        idx, pool = draw.idx, self.pool if draw.pool is None else draw.pool
        n, num_frames = idx.shape
        hw = self.size if size is None else as_size(size)
        if draw.window is not None:
            out = _crop_windows(pool[idx[:, 0].to(pool.device)], draw.window, hw)
            return out if device is None else out.to(device)
        if bool((idx == idx[:, :1]).all()):
            # a still image per sample: gather once, expand over the frames (no copy)
            out = pool[idx[:, 0].to(pool.device)][:, None].expand(n, num_frames, *pool.shape[1:])
        else:
            out = pool[idx.reshape(-1).to(pool.device)].view(n, num_frames, *pool.shape[1:])
        if hw != tuple(pool.shape[-2:]):
            flat = out.reshape(n * num_frames, 3, *pool.shape[-2:]).float()
            flat = F.interpolate(flat, size=hw, mode="bilinear", align_corners=False, antialias=True)
            out = flat.round_().clamp_(0, 255).to(torch.uint8).view(n, num_frames, 3, *hw)
        if device is not None:
            out = out.to(device)
        return out

    def __repr__(self) -> str:
        kind = f"{len(self.clip_lengths)} clips" if self.is_video else "images"
        return f"{type(self).__name__}(pool={len(self)} x 3 x {self.size[0]} x {self.size[1]}, {kind})"


def _pan_windows(n: int, num_frames: int, generator: torch.Generator | None) -> torch.Tensor:
    """``[n, T, 3]`` windows ``(scale, x, y)`` that start at random and drift and zoom at a random constant rate,
    kept inside the image."""
    u = torch.rand(n, 5, generator=generator)
    scale0 = PAN_SCALE[0] + (PAN_SCALE[1] - PAN_SCALE[0]) * u[:, 0]
    zoom = PAN_ZOOM[0] + (PAN_ZOOM[1] - PAN_ZOOM[0]) * u[:, 1]
    t = torch.arange(num_frames, dtype=torch.float32)
    scale = (scale0[:, None] * zoom[:, None] ** t).clamp(PAN_SCALE[0], 1.0)
    room = 1.0 - scale  # the centre's range in [-1, 1] units that keeps the window inside the image
    start = (u[:, 2:4] * 2 - 1)[:, None, :] * room[..., None]
    drift = (torch.rand(n, 2, generator=generator) * 2 - 1) * (2 * PAN_DRIFT)  # image side = 2 units
    centre = torch.maximum(torch.minimum(start + drift[:, None, :] * t[None, :, None], room[..., None]),
                           -room[..., None])
    return torch.cat([scale[..., None], centre], -1)


def _crop_windows(images: torch.Tensor, window: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """The ``window`` ``[n, T, 3]`` of each image ``[n, 3, h, w]`` resampled to ``size``: uint8 ``[n, T, 3, H, W]``."""
    n, num_frames = window.shape[:2]
    window = window.to(images.device)
    theta = torch.zeros(n * num_frames, 2, 3, device=images.device)
    flat = window.reshape(-1, 3)
    theta[:, 0, 0] = theta[:, 1, 1] = flat[:, 0]
    theta[:, :, 2] = flat[:, 1:]
    grid = F.affine_grid(theta, [n * num_frames, 3, *size], align_corners=False)
    src = images.float().repeat_interleave(num_frames, 0)
    out = F.grid_sample(src, grid, mode="bilinear", padding_mode="border", align_corners=False)
    return out.round_().clamp_(0, 255).to(torch.uint8).view(n, num_frames, 3, *size)
