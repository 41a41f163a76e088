"""Checks of the command line's values before a command runs, each naming the option.

:func:`check_options` checks the numbers a command was given (``--rate must be a positive
number of Hz, got -5``) and makes sure that every output path can be written (creating its
folder), so that a long run does not end in a bare OS error. Both raise an
:class:`~.exceptions.OptionError`.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
from pathlib import Path

from ..exceptions import OptionError, SpeedRatioError
from ..optional import install_hint

__all__ = ["NUMBERS", "OUTPUTS", "check_number", "check_options", "writable_file",
           "writable_folder"]  # fmt: skip

#: Numeric options: (what the value must be, whether 0 is allowed, whether it is a count).
NUMBERS = {
    "rate": ("a positive number of Hz", False, False),
    "kp": ("a non-negative number of 1/s^2", True, False),
    "kv": ("a non-negative number of 1/s", True, False),
    "tolerance": ("a positive number of metres", False, False),
    "noise": ("a non-negative number of radians", True, False),
    "velocity": ("a positive number of rad/s", False, False),
    "acceleration": ("a positive number of rad/s^2", False, False),
    "seed": ("a non-negative integer", True, True),
    "seeds": ("a positive integer", False, True),
    "sample": ("a positive integer", False, True),
    "tasks": ("a positive integer", False, True),
    "workers": ("a positive integer", False, True),
    "chunk": ("a positive integer", False, True),
    "worst": ("a non-negative integer", True, True),
}

#: The output paths of each command: option name -> "folder" or "file".
OUTPUTS = {
    "lamina": {"out": "folder", "html": "file"},
    "track": {"out": "folder", "html": "file"},
    "scenario": {"out": "folder", "html": "file"},
    "view": {"html": "file"},
    "sweep": {"out": "file", "report": "folder"},
    "campaign": {"out": "file", "report": "folder"},
}


def _shown(value) -> str:
    return f"{value:g}" if isinstance(value, float) else repr(value) if isinstance(value, str) \
        else str(value)  # fmt: skip


def check_number(name: str, value) -> None:
    """``value`` of the option ``--name`` (:data:`NUMBERS`).

    Raises:
        OptionError: a value that is not what the option takes, naming the option.
    """
    must, zero, count = NUMBERS[name]
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    ok = ok and math.isfinite(value) and (value > 0 or zero and value == 0)
    if count and ok:
        ok = float(value).is_integer()
    if not ok:
        raise OptionError(f"--{name} must be {must}, got {_shown(value)}", value)


def writable_folder(option: str, folder: Path) -> Path:
    """``folder``, created if needed, after writing a scratch file in it.

    Raises:
        OptionError: the folder cannot be created or written, naming the option.
    """
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise OptionError(f"{option} {folder}: cannot create or write this folder ({reason})",
                          str(folder)) from None  # fmt: skip
    return folder


def writable_file(option: str, path: Path) -> Path:
    """``path``, whose folder is created if needed, checked to be a writable file name.

    Raises:
        OptionError: ``path`` is a folder, or cannot be written, naming the option.
    """
    path = Path(path)
    if path.is_dir():
        raise OptionError(f"{option} {path} is a folder; give a file name", str(path))
    writable_folder(option, path.parent)
    if path.exists() and not os.access(path, os.W_OK):
        raise OptionError(f"{option} {path}: the file is not writable", str(path))
    return path


def check_options(args) -> None:
    """The numeric options and the output paths of a parsed command line (module docstring).

    Raises:
        OptionError: the first bad value, naming its option.
    """
    for name in NUMBERS:
        value = getattr(args, name, None)
        if value is not None and not isinstance(value, str):  # sweep axes are checked there
            check_number(name, value)
    for name, kind in OUTPUTS.get(getattr(args, "command", ""), {}).items():
        value = getattr(args, name, None)
        if value is not None:
            check = writable_folder if kind == "folder" else writable_file
            check(f"--{name}", value)


def error_exit(exc: Exception) -> int:
    """Print a typed error, or a missing optional module's install hint, on one line: exit 2.

    Raises:
        ModuleNotFoundError: ``exc`` itself, for a module that is no optional extra of ours.
    """
    if isinstance(exc, SpeedRatioError):
        print(f"speedratio-pin: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    name = getattr(exc, "name", None)
    if install_hint(name) is None:
        raise exc
    print(f"speedratio-pin: error: {name} is not installed: {install_hint(name)}",
          file=sys.stderr)  # fmt: skip
    return 2
