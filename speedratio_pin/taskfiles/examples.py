"""The example task files shipped with the package: ``--task example:ur5_waypoints``.

The files are the repository's ``examples/*.toml``, installed as the package data
``speedratio_pin.examples`` (``pyproject.toml`` maps that package to ``examples/``, as
``speedratio_pin.robots`` is mapped to ``robots/``); in a source checkout whose install predates
the mapping they are read from ``examples/`` beside the package.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from ..exceptions import TaskError

__all__ = ["PREFIX", "examples_dir", "names", "path", "resolve"]

#: The prefix of an example's name on the command line.
PREFIX = "example:"


def examples_dir() -> Path:
    """The folder of the example task files (module docstring)."""
    try:
        spec = importlib.util.find_spec("speedratio_pin.examples")
    except ImportError:  # pragma: no cover - a broken install
        spec = None
    if spec is not None and spec.submodule_search_locations:
        return Path(list(spec.submodule_search_locations)[0])
    return Path(__file__).resolve().parents[2] / "examples"


def names() -> list[str]:
    """The example names, ``example:NAME`` without the prefix (the file stems)."""
    return sorted(p.stem for p in examples_dir().glob("*.toml"))


def path(name: str) -> Path:
    """The task file of the example ``name`` (with or without the ``example:`` prefix).

    Raises:
        TaskError: no example has that name (listing the names).
    """
    stem = name.removeprefix(PREFIX)
    file = examples_dir() / f"{stem}.toml"
    if not stem or "/" in stem or not file.is_file():
        raise TaskError(f"no example task {name!r}", name, [PREFIX + n for n in names()])
    return file


def resolve(task: str | Path) -> Path:
    """A ``--task`` value: ``example:NAME`` is the shipped file, anything else a path."""
    text = str(task)
    return path(text) if text.startswith(PREFIX) else Path(task)
