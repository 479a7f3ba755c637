"""Looks of your own, in one file: :func:`register_look` adds a :class:`~torchrl_pqda.envs.looks.Look` to the
registry, and :func:`load_look_modules` imports the files (or modules) that register theirs, so that every entry
point takes the new name: ``make_env(look=...)``, the recipe's ``eval.looks`` (with ``eval.look_modules``) and
``recipes/eval_cvdmc.py --looks`` (with ``--look-module``).

A look file (``my_looks.py``)::

    import dataclasses
    from torchrl_pqda.envs import Look, register_look

    class Dim:                          # a FrameDistraction: reset(physics), apply(frame, physics)
        def reset(self, physics): pass
        def apply(self, frame, physics): return frame // 2

    @dataclasses.dataclass(frozen=True)
    class DimLook(Look):
        def __call__(self, seed=0): return Dim()

    register_look(DimLook("dim", family="dmc"), groups=["mine"])

then ``python recipes/pqda_sac.py 'eval.looks=[dim]' 'eval.look_modules=[my_looks.py]'``, or
``make eval-cvdmc CKPT=... LOOKS=train,mine ARGS="--look-module my_looks.py"``.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from types import ModuleType

from torchrl_pqda.envs.looks import GROUPS, LOOKS, Look

__all__ = ["load_look_modules", "register_look"]


def register_look(look: Look, *, groups: Sequence[str] = ()) -> Look:
    """Add ``look`` to :data:`~torchrl_pqda.envs.looks.LOOKS` under its name, and its name to each of ``groups``
    (:data:`~torchrl_pqda.envs.looks.GROUPS`, the names ``--looks`` expands; a new group is created).
    Registering the same look again does nothing.

    Raises:
        TypeError: ``look`` is not a :class:`Look`.
        ValueError: another look holds that name, or a group is a look's name.
    """
    if not isinstance(look, Look):
        raise TypeError(f"register_look takes a Look (a frozen dataclass with __call__(seed)), got {look!r}")
    held = LOOKS.get(look.name)
    if held is not None and held != look:
        raise ValueError(f"a look named {look.name!r} is registered already ({held!r}): pick another name")
    for group in groups:
        if group in LOOKS:
            raise ValueError(f"group {group!r} is the name of a look: pick another group name")
    LOOKS[look.name] = look
    for group in groups:
        names = GROUPS.get(group, ())
        GROUPS[group] = names if look.name in names else (*names, look.name)
    return look


def load_look_modules(modules: Iterable[str | os.PathLike]) -> list[ModuleType]:
    """Import each look file (``path/to/my_looks.py``) or module (``mypackage.looks``), which registers its
    looks (:func:`register_look`). A file's folder joins ``sys.path``, so that env worker processes unpickle its
    looks by module name; importing a module again does not run it again.

    Raises:
        FileNotFoundError: a ``.py`` path that does not exist.
        ImportError: a module that cannot be imported (its own error chained).
    """
    loaded = []
    for module in modules:
        name = str(module)
        if name.endswith(".py") or os.sep in name:
            path = Path(name).expanduser().resolve()
            if not path.is_file():
                raise FileNotFoundError(f"look file {name!r} does not exist (resolved to {path})")
            folder = str(path.parent)
            if folder not in sys.path:
                sys.path.insert(0, folder)
            name = path.stem
        try:
            loaded.append(importlib.import_module(name))
        except ImportError as err:
            raise ImportError(f"look module {str(module)!r} cannot be imported: {err}") from err
    return loaded
