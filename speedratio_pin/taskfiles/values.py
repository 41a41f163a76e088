"""Reading the values of a task file: typed numbers, vectors, tables and keys, or a TaskError.

Every reader names the key (``[section].key``) and what it must be in its error, so that a
task file's mistakes are reported before anything is built (:mod:`.taskfile`,
:mod:`.taskfile_paths`).
"""

from __future__ import annotations

import difflib
import math
import sys
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..checks import short, short_path
from ..exceptions import TaskError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "FORMAT_KEYS",
    "MAX_GAIN",
    "MAX_MAGNITUDE",
    "check_keys",
    "finite",
    "integer",
    "number",
    "read_toml",
    "string",
    "table",
    "vector",
    "where",
]

#: Largest |length|, |offset| [m] and |angle| [rad] a task file may give.
MAX_MAGNITUDE = 1e3
#: Largest kp [1/s²] and kv [1/s].
MAX_GAIN = 1e6
#: The keys of each table of the format ("": top level); a path type's own keys are its
#: registration's (:mod:`.taskfile_paths`).
FORMAT_KEYS = {
    "": (
        "robot", "tip", "points", "locked", "root_joint", "q0", "lead", "rate", "kp", "kv",
        "order", "hold", "timing", "limits", "path",
    ),
    "timing": ("duration", "degree"),
    "limits": ("velocity", "acceleration"),
    "path": ("type",),
    "waypoint": ("position", "rotation"),
}  # fmt: skip


def finite(value) -> bool:
    """True for a finite int or float (False for an int too large to be a float)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def where(section: str, key: str) -> str:
    """How messages name ``key`` of ``section``: ``[section].key``, or ``key`` at top level."""
    return f"[{section}].{key}" if section else key


def check_keys(
    table: dict, section: str, valid: tuple[str, ...], path_keys: Mapping[str, tuple] = {}
) -> None:
    """A :class:`TaskError` for the first key of ``table`` not in ``valid``.

    It names the closest valid key (a typo) or the table the key belongs to
    (:data:`FORMAT_KEYS`, or a path type's keys in ``path_keys``).

    Raises:
        TaskError: the first unknown key, with the closest valid one or its right table.
    """
    for key in table:
        if key in valid:
            continue
        elsewhere = [
            s or "top level" for s, keys in FORMAT_KEYS.items() if key in keys and s != section
        ]
        elsewhere += [f"[path] of type {t!r}" for t, keys in path_keys.items() if key in keys]
        close = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        if elsewhere and section != "path":
            hint += f" ({short(key)} belongs to {elsewhere[0]})"
        raise TaskError(
            f"task file: unknown key {short(where(section, key))}{hint}", key, sorted(valid)
        )


def table(spec: dict, key: str, required: bool = False) -> dict:
    """The table ``spec[key]`` ({} when absent and not ``required``), else a TaskError.

    Raises:
        TaskError: a missing required table, or a value that is not a table.
    """
    if key not in spec:
        if required:
            raise TaskError(f"task file: no [{key}] table", key)
        return {}
    value = spec[key]
    if not isinstance(value, dict):
        raise TaskError(f"task file: [{key}] must be a table, got {short(value)}", value)
    return value


def number(table: dict, key: str, default=None, section: str = "", low=-math.inf,
            high=math.inf, positive=False, nonzero=False) -> float:  # fmt: skip
    """``table[key]`` (or ``default``) as a finite float in [low, high], else a TaskError.

    Raises:
        TaskError: missing (with no default), not a finite number, or out of its range.
    """
    value = table.get(key, default)
    name = where(section, key)
    if value is None:
        raise TaskError(f"task file: {short(name)} is missing", key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not finite(value):
        raise TaskError(
            f"task file: {short(name)} must be a finite number, got {short(value)}", value
        )
    if (positive and not value > 0) or (nonzero and value == 0) or not low <= value <= high:
        need = "positive" if positive else "non-zero" if nonzero else "within"
        raise TaskError(
            f"task file: {short(name)} must be {need} [{low:g}, {high:g}], got {short(value)}",
            value,
        )
    return float(value)


def integer(table: dict, key: str, default: int, choices: tuple[int, ...], section="") -> int:
    """``table[key]`` (or ``default``) as one of the integers ``choices``, else a TaskError.

    Raises:
        TaskError: not one of ``choices``.
    """
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value not in choices:
        raise TaskError(
            f"task file: {short(where(section, key))} must be an integer, one of "
            f"{', '.join(map(str, choices))}; got {short(value)}",
            value,
            choices,
        )
    return value


def vector(table: dict, key: str, size: int = 3, default=None, nonzero=False,
            section: str = "path", bound: float = MAX_MAGNITUDE) -> np.ndarray:  # fmt: skip
    """``table[key]`` (or ``default``): ``size`` finite numbers within ``bound``, or a TaskError.

    Raises:
        TaskError: not ``size`` finite numbers within ``bound`` (or zero with ``nonzero``).
    """
    value = table.get(key, default)
    ok = (
        isinstance(value, list)
        and len(value) == size
        and all(not isinstance(x, bool) and isinstance(x, (int, float)) and finite(x)
                for x in value)
    )  # fmt: skip
    arr = np.array(value, dtype=float) if ok else None
    if arr is None or np.abs(arr).max() > bound or (nonzero and not arr.any()):
        need = "non-zero " if nonzero else ""
        raise TaskError(
            f"task file: {short(where(section, key))} must be {size} finite {need}numbers of size "
            f"at most {bound:g}, got {short(value)}",
            value,
        )
    return arr


def string(spec: dict, key: str) -> str | None:
    """``spec[key]`` as a string, None when absent, else a TaskError.

    Raises:
        TaskError: a value that is not a string.
    """
    value = spec.get(key)
    if value is not None and not isinstance(value, str):
        raise TaskError(f"task file: {short(key)} must be a string, got {short(value)}", value)
    return value


def read_toml(path: Path) -> dict:
    """The TOML of a task file; a TaskError when unreadable, not UTF-8, bad TOML or too deep.

    Raises:
        TaskError: the file cannot be read, is not UTF-8, not valid TOML, or nests too deeply.
    """
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise TaskError(f"cannot read task file {short_path(path)}: {exc}", str(path)) from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TaskError(
            f"task file {short_path(path)} is not UTF-8 text (byte {exc.start}: "
            f"{raw[exc.start : exc.start + 1]!r})",
            str(path),
        ) from exc
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TaskError(
            f"task file {short_path(path)} is not valid TOML: {exc}", str(path)
        ) from exc
    except ValueError as exc:  # an integer longer than Python converts (tomllib lets it through)
        raise TaskError(
            f"task file {short_path(path)} has an integer too long to read (more digits than "
            "Python converts; no value of the format needs that many)",
            str(path),
        ) from exc
    except RecursionError as exc:
        raise TaskError(f"task file {short_path(path)} nests too deeply", str(path)) from exc
