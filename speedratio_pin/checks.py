"""Input checks shared by the robot, geometry, pose and task-file layers.

Each check turns a user value into a float array or a name, or raises the caller's typed
error: the domain error (a ``ValueError``) for a wrong shape, a NaN or a value out of range,
and its ``...TypeError`` twin for a value of the wrong type (a string, a dict, None, complex).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import SpeedRatioError, type_error_of

__all__ = [
    "real_array",
    "real_number",
    "scalar",
    "name",
    "vector",
    "short",
    "short_path",
    "ECHO_LIMIT",
    "PATH_ECHO_LIMIT",
]


#: Most characters of a user's value that an error message echoes (:func:`short`).
ECHO_LIMIT = 80
#: The same for a file path (a path that exists is bounded by the OS; this bounds the others).
PATH_ECHO_LIMIT = 240


def short(value: Any, limit: int = ECHO_LIMIT) -> str:
    """``repr(value)``, cut to ``limit`` characters with "…": how error messages echo a value.

    Never raises: an integer past Python's int-to-string limit is named by its size, a value
    nested too deeply by its type.
    """
    try:
        text = repr(value)
    except ValueError:  # int beyond sys.get_int_max_str_digits()
        text = f"<an integer of {value.bit_length()} bits>"
    except RecursionError:
        text = f"<a {type(value).__name__} nested too deeply to show>"
    return text if len(text) <= limit else text[: limit - 1] + "…"


def short_path(path: Any) -> str:
    """:func:`short` of ``str(path)`` with :data:`PATH_ECHO_LIMIT`."""
    return short(str(path), PATH_ECHO_LIMIT)


def _is_real(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(
        x, (bool, np.bool_)
    )


def _to_float_array(
    value: Any, what: str, error: type[Exception], type_error: type[Exception]
) -> np.ndarray:
    """``value`` (not yet a float64 array) converted to one, or ``error`` / ``type_error``."""
    if value is None or isinstance(value, (str, bytes, dict, set)) or hasattr(value, "keys"):
        raise type_error(f"{what} must be real numbers, got {short(value)}", value)
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:  # ragged nesting
        raise error(
            f"{what} must be a rectangular array of numbers, got {short(value)}", value
        ) from exc
    kind = arr.dtype.kind
    if kind == "O":
        if not all(_is_real(x) for x in arr.ravel().tolist()):
            raise type_error(f"{what} must be real numbers, got {short(value)}", value)
        try:
            arr = arr.astype(float)
        except (TypeError, ValueError) as exc:
            raise type_error(f"{what} must be real numbers, got {short(value)}", value) from exc
        except OverflowError as exc:  # an int beyond the floats
            raise error(f"{what} must be finite, got {short(value)}", value) from exc
    elif kind not in "iuf":
        raise type_error(f"{what} must be real numbers, got {short(value)}", value)
    return np.asarray(arr, dtype=float)


def real_array(
    value: Any,
    what: str,
    error: type[Exception],
    type_error: type[Exception],
    shape: tuple[int | None, ...] | None = None,
    finite: bool = True,
) -> np.ndarray:
    """``value`` as a float array, or ``error`` / ``type_error``.

    Args:
        value: numbers, a (nested) sequence of numbers or an array.
        what: how the message names the value (e.g. ``"q"``).
        error: raised for a ragged or wrongly shaped array and for NaN/inf entries.
        type_error: raised for strings, mappings, None, booleans, complex or other non-numbers.
        shape: required shape; None entries match any size. None: any shape.
        finite: reject NaN and inf.

    Raises:
        type_error: ``value`` is not numbers (a string, a mapping, None, a boolean, complex).
        error: a ragged array, a shape other than ``shape``, or (with ``finite``) NaN or inf.
    """
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        arr = value
    else:
        arr = _to_float_array(value, what, error, type_error)
    if shape is not None and (
        arr.ndim != len(shape) or any(s is not None and n != s for n, s in zip(arr.shape, shape))
    ):
        sizes = ["N" if s is None else str(s) for s in shape]
        want = f"({', '.join(sizes)}{',' if len(shape) == 1 else ''})"
        raise error(f"{what} must have shape {want}, got {arr.shape}", arr.shape)
    if finite and not np.isfinite(arr).all():
        raise error(f"{what} must be finite, got {short(arr.tolist())}", arr)
    return arr


def real_number(
    value: Any,
    what: str,
    error: type[Exception],
    type_error: type[Exception],
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
) -> float:
    """``value`` as a finite float in [low, high] (low excluded with ``low_open``).

    Raises:
        type_error: ``value`` is not a real number.
        error: not finite, or outside [low, high].
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise type_error(f"{what} must be a real number, got {short(value)}", value)
    try:
        number = float(value)
    except OverflowError:  # an int beyond the floats
        number = math.inf if value > 0 else -math.inf
    if not math.isfinite(number):
        raise error(f"{what} must be finite, got {short(value)}", value)
    if number < low or number > high or (low_open and number == low):
        bracket = "(" if low_open else "["
        raise error(f"{what} must be in {bracket}{low:g}, {high:g}], got {short(value)}", value)
    return number


def scalar(
    value: Any,
    what: str,
    error: type[SpeedRatioError],
    low: float = 0.0,
    closed: bool = False,
    inf: bool = False,
    type_error: type[Exception] | None = None,
) -> float:
    """``value`` as a float above ``low`` (or equal with ``closed``), finite unless ``inf``.

    The check of every numeric setting of the tracker and the simulation: a number-like value
    (an int, a float, a numpy scalar) passes, a string, None, a bool or complex does not.

    Args:
        value: the user's value.
        what: how the message names it (the parameter's name).
        error: raised for a number out of range.
        low: the bound; ``closed`` lets ``value`` equal it.
        closed: accept ``low`` itself.
        inf: accept +inf (no bound).
        type_error: raised for a value that is not a real number; default the
            ``...TypeError`` twin of ``error`` (:func:`~.exceptions.type_error_of`).

    Raises:
        type_error: ``value`` is not a real number.
        error: NaN, at or below ``low`` (below with ``closed``), or inf without ``inf``.
    """
    if low == 0:
        need = "a non-negative number" if closed else "a positive number"
    else:
        need = f"a number {'>=' if closed else '>'} {low:g}"
    number = None
    if not isinstance(value, (bool, np.bool_, str, bytes)):
        try:
            number = float(value)
        except (TypeError, ValueError):
            pass
        except OverflowError:  # an int beyond the floats
            number = math.inf if value > 0 else -math.inf
    if number is None:
        raise (type_error or type_error_of(error))(
            f"{what} must be {need}, got {short(value)}", value
        )
    if not (number >= low if closed else number > low) or not (inf or math.isfinite(number)):
        raise error(f"{what} must be {need}{'' if inf else ' (finite)'}, got {short(value)}", value)
    return number


def name(value: Any, what: str, type_error: type[Exception], choices: Sequence[str] | None = None):
    """``value`` if it is a string, else ``type_error`` listing ``choices``.

    Raises:
        type_error: ``value`` is not a string.
    """
    if not isinstance(value, str):
        raise type_error(f"{what} must be a name (a string), got {short(value)}", value, choices)
    return value


def is_file(path) -> bool:
    """``Path(path).is_file()``, False where the OS refuses the name (too long, bad bytes)."""
    try:
        return Path(path).is_file()
    except (OSError, ValueError):
        return False


def vector(x, size: int, what: str, error, type_error, hint: str = "") -> np.ndarray:
    """``x`` as a finite float array of shape (size,), else ``error``.

    ``type_error`` for a value that is not numbers; ``hint`` ends the shape error's message.

    Raises:
        type_error: ``x`` is not numbers.
        error: another shape, or a NaN or inf entry.
    """
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (size,):
        arr = x
    else:
        arr = real_array(x, what, error, type_error, finite=False)
        if arr.shape != (size,):
            raise error(f"{what} must have shape ({size},), got {arr.shape}{hint}", arr.shape)
    if not np.isfinite(arr).all():  # (arr @ arr would overflow on 1e300 entries)
        raise error(f"{what} has non-finite entries: {short(arr.tolist())}", arr)
    return arr
