"""Disk space for a run's replay buffer: checked before the first step, reserved when the memmaps are made.

A run's peak on disk is its buffer's memmap files (the scratch folder, at their full capacity from the first
write), two buffer generations in its ``run_dir`` (a checkpoint writes the new one before it removes the old one)
and the checkpoint itself. :func:`check_disk_space` compares that with the free space of each filesystem
involved and refuses with the numbers; :func:`reserve` allocates a memmap file's blocks up front
(``posix_fallocate``), so a full disk is an ``OSError`` naming the file when the buffer is made, never a
``SIGBUS`` in the middle of a run.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path

from tensordict.utils import unravel_key

__all__ = ["check_disk_space", "reserve", "run_disk_needs", "stored_row_bytes"]

GB = 2**30


def reserve(path: str | os.PathLike, size: int) -> None:
    """Allocate ``size`` bytes of the file at ``path`` on disk now (a no-op where the OS has no fallocate).

    Raises:
        OSError: the filesystem has no room; the message names the file and the size.
    """
    if not hasattr(os, "posix_fallocate") or size <= 0:
        return
    fd = os.open(path, os.O_RDWR)
    try:
        os.posix_fallocate(fd, 0, size)
    except OSError as err:
        if err.errno in (getattr(os, "EOPNOTSUPP", -1), 95):  # a filesystem without fallocate: nothing to reserve
            return
        raise OSError(err.errno, f"no room for {size / GB:.2f} GB of the replay buffer at {str(path)!r} "
                                 f"({os.strerror(err.errno)}): free some space or set buffer.scratch_dir "
                                 "to a larger disk") from err
    finally:
        os.close(fd)


def stored_row_bytes(storage, row) -> int:
    """Bytes one step takes in ``storage``: its entries, a frame key's one newest frame (a frame-stack storage
    stores each frame once and no ``("next", key)``), plus the storage's own indices.

    Args:
        storage: the buffer's storage (a ``FrameStackStorage`` has ``frame_keys`` and ``frame_stack``).
        row: one step as the buffer is extended with it, batch ``[1]``.
    """
    frame_keys = {unravel_key(k) for k in getattr(storage, "frame_keys", ())}
    k = getattr(storage, "frame_stack", 1)
    total = 64  # stamps and the frame history of a row
    for key, value in row.items(include_nested=True, leaves_only=True):
        key, nbytes = unravel_key(key), value.numel() * value.element_size()
        if key in frame_keys:
            total += nbytes // k
        elif not (isinstance(key, tuple) and key[0] == "next" and unravel_key(key[1:]) in frame_keys):
            total += nbytes
    return total


def _existing(path: Path) -> Path:
    path = path.absolute()
    while not path.exists():
        path = path.parent
    return path


def run_disk_needs(buffer_bytes: int, checkpoint_bytes: int, scratch_dir: str | os.PathLike | None,
                   run_dir: str | os.PathLike, save_buffer: bool = True) -> dict[Path, int]:
    """Bytes a run needs at its peak on each filesystem, keyed by an existing folder of it."""
    scratch = _existing(Path(scratch_dir) if scratch_dir else Path(tempfile.gettempdir()))
    run = _existing(Path(run_dir))
    needs: dict[Path, int] = {}
    for folder, size in ((scratch, buffer_bytes), (run, (2 * buffer_bytes if save_buffer else 0) + checkpoint_bytes)):
        same = next((k for k in needs if os.stat(k).st_dev == os.stat(folder).st_dev), folder)
        needs[same] = needs.get(same, 0) + size
    return needs


def check_disk_space(needs: Mapping[Path, int], what: str = "") -> None:
    """Refuse when a filesystem of ``needs`` (from :func:`run_disk_needs`) has less free space than asked.

    Raises:
        OSError: naming the folder, the bytes needed at the run's peak and the bytes free.
    """
    for folder, size in needs.items():
        free = shutil.disk_usage(folder).free
        if free < size:
            raise OSError(f"not enough disk for this run at {str(folder)!r}: it needs {size / GB:.2f} GB at its peak "
                          f"({what}), {free / GB:.2f} GB are free. Free some space, point buffer.scratch_dir or "
                          "run_dir at a larger disk, lower buffer.capacity, or set checkpoint.save_buffer=false.")
