"""The git commit of a checkout: what a run checkpoint records, and what an exported policy's manifest names."""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

__all__ = ["code_version"]

PACKAGE_DIR = Path(__file__).resolve().parent


@functools.cache
def _git(path: str, *args: str) -> str | None:
    try:
        proc = subprocess.run(["git", "-C", path, *args], capture_output=True, text=True, timeout=20, check=False)
    except (OSError, subprocess.SubprocessError):  # no git, or a hung one
        return None
    return proc.stdout.strip() if proc.returncode == 0 else None


def code_version(path: str | Path = PACKAGE_DIR) -> dict | None:
    """``{"commit", "dirty"}`` of the git checkout holding ``path`` (default: this package's code), or ``None``
    where ``path`` (a folder, or a file: its folder) is in no git checkout (an installed wheel) or git is missing. ``dirty``: tracked files differ
    from the commit (untracked files are not counted). Read once per path and process.

    Examples:
        >>> version = code_version()
        >>> version is None or (len(version["commit"]) == 40 and isinstance(version["dirty"], bool))
        True
    """
    resolved = Path(path).resolve()
    path = str(resolved if resolved.is_dir() else resolved.parent)
    commit = _git(path, "rev-parse", "HEAD")
    if not commit:
        return None
    status = _git(path, "status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": bool(status)}
