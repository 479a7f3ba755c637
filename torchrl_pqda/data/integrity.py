"""File digests of a saved replay buffer: what a resume checks before it loads a single row.

A buffer folder records, for every file in it, its size and a CRC-32 of its bytes. A truncated memmap (its size),
a zeroed or overwritten block (its CRC) and a deleted file (its name) are then refused at load, naming the file,
instead of training on zeros or failing at the first sample. CRC-32 is not a cryptographic hash: it catches
damage, not tampering, and costs one read of the folder (about 1 GB/s here).
"""

from __future__ import annotations

import os
import zlib
from pathlib import Path

__all__ = ["BufferDamaged", "file_digests", "verify_files"]

_CHUNK = 4 * 2**20


class BufferDamaged(ValueError):
    """A saved buffer's file is missing, or its size or CRC differs from what was recorded when it was saved."""


def _crc32(path: Path) -> int:
    crc = 0
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            crc = zlib.crc32(chunk, crc)
    return crc


def file_digests(folder: str | os.PathLike, skip: tuple[str, ...] = ()) -> dict[str, dict[str, int]]:
    """``{relative path: {"bytes": size, "crc32": crc}}`` for every file under ``folder`` (but ``skip``'s names).

    Examples:
        >>> import tempfile
        >>> folder = Path(tempfile.mkdtemp())
        >>> _ = (folder / "a.bin").write_bytes(b"abc")
        >>> file_digests(folder)
        {'a.bin': {'bytes': 3, 'crc32': 891568578}}
    """
    folder = Path(folder)
    files = sorted(p for p in folder.rglob("*") if p.is_file() and p.name not in skip)
    return {p.relative_to(folder).as_posix(): {"bytes": p.stat().st_size, "crc32": _crc32(p)} for p in files}


def verify_files(folder: str | os.PathLike, recorded: dict[str, dict[str, int]]) -> None:
    """Check every file ``recorded`` lists under ``folder``: present, same size, same CRC-32.

    Raises:
        BufferDamaged: naming the first file that is missing, has another size, or has other bytes.
    """
    folder = Path(folder)
    for name, want in recorded.items():
        path = folder / name
        if not path.is_file():
            raise BufferDamaged(f"{str(path)!r} is missing from the saved buffer (it was saved with {len(recorded)} "
                                "files): the run cannot resume exactly; restore the file or start a new run.")
        size = path.stat().st_size
        if size != want["bytes"]:
            raise BufferDamaged(f"{str(path)!r} has {size} bytes but was saved with {want['bytes']} (truncated or "
                                "grown): the run cannot resume exactly; restore the file or start a new run.")
        if _crc32(path) != want["crc32"]:
            raise BufferDamaged(f"{str(path)!r} has other bytes than were saved (CRC-32 differs: a zeroed or "
                                "overwritten block): the run cannot resume exactly; restore it or start a new run.")
