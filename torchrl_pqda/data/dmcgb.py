"""DMControl-GB's test data: its layout, a fetcher from its public repository, a verifier, and where to find it.

DMControl-GB (Hansen & Wang) ships its test data inside its repository,
``nicklashansen/dmcontrol-generalization-benchmark``, under ``src/env/data/``: ``video_easy/video0-9.mp4`` (10
clips), ``video_hard/video0-99.mp4`` (100 clips), ``color_easy.pt`` and ``color_hard.pt`` (100 colour sets each);
its video wrapper reads ``video{i}.mp4`` for ``i`` in ``range(10)`` / ``range(100)`` and asserts frames of at least
100x100 pixels. A data root here has the same four parts::

    <root>/video_easy/video0.mp4 .. video9.mp4
    <root>/video_hard/video0.mp4 .. video99.mp4
    <root>/color_easy.pt
    <root>/color_hard.pt

``python -m torchrl_pqda.data.dmcgb fetch --dest data/dmcgb`` (``make data``) downloads them on a
machine with internet, verifies them and prints the config line that uses them;
``python -m torchrl_pqda.data.dmcgb verify ROOT`` checks a root. ``--source`` takes any base URL with that layout
(a ``file://`` mirror included).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import urllib.request
from collections.abc import Sequence
from pathlib import Path

from torchrl_pqda.media import FrameSource

__all__ = ["DEFAULT_SOURCE", "LAYOUT", "MIN_SIZE", "fetch", "find_root", "layout_files", "verify"]

#: DMC-GB's test data as raw files of its public repository (``main`` branch).
DEFAULT_SOURCE = "https://raw.githubusercontent.com/nicklashansen/dmcontrol-generalization-benchmark/main/src/env/data"
#: Clips per video level and colour sets per colour level, as DMC-GB's wrappers read them.
LAYOUT = {"video_easy": 10, "video_hard": 100, "color_easy": 100, "color_hard": 100}
#: DMC-GB's video wrapper asserts frames at least this wide and high.
MIN_SIZE = 100
#: Where the data is looked for, after ``$PQDA_DMCGB_ROOT``: ``make data``'s folder, then the shared data
#: folder beside the repository (relative to the repository root).
SEARCH = ("data/dmcgb", "../shared/data/dmcgb")
ENV_VAR = "PQDA_DMCGB_ROOT"


def layout_files() -> list[str]:
    """The relative paths of a DMC-GB data root, in download order (colour files, then the clips).

    Examples:
        >>> files = layout_files()
        >>> len(files), files[:3], files[-1]
        (112, ['color_easy.pt', 'color_hard.pt', 'video_easy/video0.mp4'], 'video_hard/video99.mp4')
    """
    return ["color_easy.pt", "color_hard.pt",
            *(f"{level}/video{i}.mp4" for level in ("video_easy", "video_hard") for i in range(LAYOUT[level]))]


def find_root() -> Path | None:
    """The DMC-GB data root of this checkout: ``$PQDA_DMCGB_ROOT``, else the first of :data:`SEARCH` (relative
    to the repository root) that exists, resolved (two checkouts beside it name it alike, so their evaluations
    record the same source), else ``None``.

    Raises:
        FileNotFoundError: ``$PQDA_DMCGB_ROOT`` is set to something that is not a folder.
    """
    if os.environ.get(ENV_VAR):
        root = Path(os.environ[ENV_VAR]).expanduser()
        if not root.is_dir():
            raise FileNotFoundError(f"${ENV_VAR}={str(root)!r} is not a folder")
        return root
    repo = Path(__file__).resolve().parents[2]
    return next(((repo / p).resolve() for p in SEARCH if (repo / p).is_dir()), None)


def verify(root: str | os.PathLike, *, counts: dict[str, int] | None = None) -> list[str]:
    """Checks a DMC-GB data root: clip and colour-set counts, every clip decodes, frames of at least
    :data:`MIN_SIZE` pixels, colour files DMC-GB's format. Returns one line per part (a problem starts with
    ``"PROBLEM"``; a level with fewer clips than DMC-GB's, all of which decode, with ``"PARTIAL"``: evaluation
    uses what it has and walks those clips in order).

    Args:
        root: the data root.
        counts: the counts expected per part (default :data:`LAYOUT`, DMC-GB's).
    """
    from torchrl_pqda.envs.color_sets import load_color_file
    from torchrl_pqda.media.verify import verify_source

    root = Path(root)
    counts = {**LAYOUT, **(counts or {})}
    lines = []
    for level in ("video_easy", "video_hard"):
        try:
            report = verify_source(FrameSource.videos(root / level), count=counts[level], min_size=MIN_SIZE)
        except (FileNotFoundError, ValueError) as err:
            lines.append(f"PROBLEM {level}: {err}")
            continue
        short = [p for p in report.problems if p.startswith("found ")]  # fewer clips than DMC-GB's
        broken = [p for p in report.problems if p not in short]
        if short and not broken and 0 < len(report.source) < counts[level]:
            lines.append(f"PARTIAL {level}: {len(report.source)} of DMC-GB's {counts[level]} clips, all decode "
                         f"({report.source.root})")
            continue
        lines.append(("" if report.ok else "PROBLEM ") + f"{level}: {report.summary()}")
        lines += [f"PROBLEM   {p}" for p in report.problems[:10]]
    for level in ("color_easy", "color_hard"):
        try:
            sets = load_color_file(root / f"{level}.pt")
        except (FileNotFoundError, ValueError) as err:
            lines.append(f"PROBLEM {level}: {err}")
            continue
        status = "ok" if len(sets) == counts[level] else f"expected {counts[level]}"
        lines.append(("" if len(sets) == counts[level] else "PROBLEM ") + f"{level}: {len(sets)} sets: {status}")
    return lines


def fetch(dest: str | os.PathLike, source: str = DEFAULT_SOURCE, *, force: bool = False, log=print) -> list[str]:
    """Downloads DMC-GB's data root (:func:`layout_files`) from ``source`` into ``dest``, then :func:`verify`.

    Files already in ``dest`` are kept unless ``force``; each download goes to a temporary file renamed when
    complete, so an interrupted fetch leaves no truncated clip.

    Args:
        dest: the data root to write.
        source: base URL of the layout (``https://``, ``file://``, anything ``urllib`` opens).
        force: download files that are already there again.
        log: called with one line per file.

    Returns:
        :func:`verify`'s lines.

    Raises:
        OSError: a download failed (the message names the URL).
    """
    dest = Path(dest)
    for rel in layout_files():
        target = dest / rel
        if target.is_file() and not force:
            log(f"kept       {target}")
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        url = f"{source.rstrip('/')}/{rel}"
        tmp = target.with_name(target.name + ".part")
        try:
            with urllib.request.urlopen(url, timeout=60) as response, tmp.open("wb") as f:
                shutil.copyfileobj(response, f)
        except OSError as err:
            tmp.unlink(missing_ok=True)
            raise OSError(f"downloading {url} failed: {err}") from err
        tmp.replace(target)
        size = target.stat().st_size
        log(f"fetched    {target} ({size / 1e6:.1f} MB)" if size >= 1e5 else f"fetched    {target} ({size} bytes)")
    return verify(dest)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    f = sub.add_parser("fetch", help="download DMC-GB's clips and colour sets, verify them")
    f.add_argument("--dest", default="data/dmcgb", help="data root to write (default: data/dmcgb)")
    f.add_argument("--source", default=DEFAULT_SOURCE, help="base URL of the layout (default: DMC-GB's repository)")
    f.add_argument("--force", action="store_true", help="download files that are already there again")
    v = sub.add_parser("verify", help="check a data root")
    v.add_argument("root", nargs="?", default=None, help="data root (default: $PQDA_DMCGB_ROOT, data/dmcgb, "
                                                         "../shared/data/dmcgb)")
    args = p.parse_args(argv)
    if args.command == "fetch":
        root = Path(args.dest)
        try:
            lines = fetch(root, args.source, force=args.force)
        except OSError as err:
            print(f"{err}\nNo DMC-GB data was fetched into {root}. Instead, you can:\n"
                  f"  - fetch from a copy: make data DATA_SOURCE=file:///path/to/dmcgb (any base URL with its layout)\n"
                  f"  - use a copy in place: export {ENV_VAR}=/path/to/dmcgb, or eval.dmcgb_root=/path/to/dmcgb\n"
                  f"  - run without it: the embedded test looks (held-out photographs, the seeded colour model)",
                  file=sys.stderr)
            return 1
    else:
        root = Path(args.root) if args.root else find_root()
        if root is None:
            print(f"no DMC-GB data root found (${ENV_VAR}, {', '.join(SEARCH)}); fetch one with `make data`")
            return 1
        lines = verify(root)
    print("\n".join(lines))
    if any(line.startswith("PROBLEM") for line in lines):
        print(f"{root}: not a usable DMC-GB data root (see the PROBLEM lines)")
        return 1
    root = root.resolve()
    partial = " (partial: fewer clips than DMC-GB's, see above)" if any(ln.startswith("PARTIAL") for ln in lines) else ""
    print(f"DMC-GB data verified at {root}{partial}. Use it with:\n"
          f"  python recipes/pqda_sac.py eval.dmcgb_root={root} 'eval.looks=[video_easy,video_hard]'\n"
          f"  make eval-cvdmc DMCGB_ROOT={root}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
