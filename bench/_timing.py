"""What the benches share: round-robin medians (load drift hits every variant alike), the command line and the
versions written with each result."""

from __future__ import annotations

import json
import os
import platform
import shlex
import statistics
import sys
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path


def env_prefix() -> str:
    """The allocator setting a timing depends on, as a shell prefix for the command line written with results."""
    value = os.environ.get("MALLOC_MMAP_THRESHOLD_")
    return f"MALLOC_MMAP_THRESHOLD_={value} " if value else ""


def bench_command(argv: list[str] | None = None) -> str:
    """The command that ran this bench as a user types it (``python -m bench.<name> <args>``), with
    :func:`env_prefix`: what a result file records, never a path of this machine."""
    spec = getattr(sys.modules["__main__"], "__spec__", None)
    name = spec.name if spec is not None else f"bench.{Path(sys.argv[0]).stem}"
    args = sys.argv[1:] if argv is None else argv
    return env_prefix() + shlex.join(["python", "-m", name, *args])


def add_output(parser, folder: str, name: str) -> None:
    """``--out``, the folder a bench writes to, and ``--name``, the stem of its files there (every bench alike)."""
    parser.add_argument("--out", default=folder, help=f"folder the results go to (default {folder})")
    parser.add_argument("--name", default=name, help=f"their file stem: <out>/<name>.md and .json (default {name})")


def output_stem(args) -> Path:
    """``<out>/<name>``: where :func:`write_results` writes a bench's ``.md`` and ``.json``."""
    return Path(args.out) / args.name


def time_round_robin(fns: dict[str, Callable[[], object]], rounds: int, warmup: int = 1) -> dict[str, float]:
    """Median seconds per call of each function, calling each once per round in turn."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    for r in range(warmup + rounds):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            if r >= warmup:
                times[name].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


#: the packages a bench's figures depend on: rendering (a rebuilt mujoco renders other pixels), timing, masks
PACKAGES = ("torch", "torchrl", "tensordict", "numpy", "opencv-python-headless", "mujoco", "dm-control")


def versions() -> dict[str, str]:
    """Python's and the installed ``PACKAGES``' versions (a package not installed is left out)."""
    found = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return found


def write_results(out: str | Path, result: dict, lines: list[str]) -> None:
    """Write ``<out>.json`` (the figures, with the ``versions()`` that made them) and ``<out>.md`` (the table
    ``lines``), and print the table."""
    out = Path(out)
    write_table(out, lines)  # makes the folder
    out.with_suffix(".json").write_text(json.dumps({**result, "versions": versions()}, indent=2))
    print(f"wrote {out.with_suffix('.md')} and {out.with_suffix('.json')}")


def write_table(out: str | Path, lines: list[str]) -> None:
    """Write ``<out>.md`` (the table ``lines``) and print the table: :func:`write_results` without the JSON, for
    tables rewritten from a saved one."""
    md = Path(out).with_suffix(".md")
    md.parent.mkdir(parents=True, exist_ok=True)
    md.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
