"""The JSON-lines records file of a sweep: read, and repaired when a sweep resumes from it.

A line is a record when it is UTF-8, JSON, an object, and has a string ``key``, a ``status``
among :data:`.campaign.STATUSES` and ``task`` and ``settings`` objects (what the resume and the
reports read). Any other line (a line an interruption cut short, bytes that are not UTF-8, a
list, a list-valued key) is *unreadable*:

- :func:`read_records` skips it (a reader never changes the file);
- :func:`repair_records`, which :func:`.engine.run` calls before it resumes, moves it into
  ``OUT.rejected`` (the same folder, appended to, bytes as they were) and rewrites ``OUT`` with
  the valid records only, so that the file stays valid JSON lines for any other reader
  (pandas, jq). Each unreadable line's run, if it was one, runs again.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from .campaign import STATUSES

__all__ = ["read_records", "repair_records", "rejected_path", "is_record"]


def is_record(value) -> bool:
    """True for a record's shape: an object with a str key, a known status, task and settings."""
    return (
        isinstance(value, dict)
        and isinstance(value.get("key"), str)
        and isinstance(value.get("status"), str)
        and value["status"] in STATUSES
        and isinstance(value.get("task"), dict)
        and isinstance(value.get("settings"), dict)
    )


def _parse(line: bytes) -> dict | None:
    """The record of one line, or None for an unreadable line."""
    try:
        value = json.loads(line.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):  # (JSONDecodeError: ValueError)
        return None
    return value if is_record(value) else None


def _split(path: Path) -> tuple[list[dict], list[bytes]]:
    """The records of ``path`` and its unreadable lines (as bytes), in file order."""
    records: list[dict] = []
    rejected: list[bytes] = []
    if not path.is_file():
        return records, rejected
    with path.open("rb") as file:
        for line in file:
            record = _parse(line)
            if record is None:
                rejected.append(line)
            else:
                records.append(record)
    return records, rejected


def read_records(path: str | Path) -> list[dict]:
    """The records of a JSON-lines file; unreadable lines (a cut last line, ...) are skipped."""
    return _split(Path(path))[0]


def rejected_path(path: str | Path) -> Path:
    """Where :func:`repair_records` moves the unreadable lines of ``path``: ``path.rejected``."""
    path = Path(path)
    return path.with_name(path.name + ".rejected")


def repair_records(path: str | Path) -> tuple[list[dict], int]:
    """The records of ``path``, after moving its unreadable lines into :func:`rejected_path`.

    ``path`` is rewritten (through a temporary file in its folder, then renamed) with its valid
    records only, in order, when it had unreadable lines; it is left as it is otherwise.

    Returns:
        The valid records and how many lines were moved.
    """
    path = Path(path)
    records, rejected = _split(path)
    if not rejected:
        return records, 0
    with rejected_path(path).open("ab") as file:
        file.writelines(line if line.endswith(b"\n") else line + b"\n" for line in rejected)
    temporary = path.with_name(path.name + ".tmp")
    with temporary.open("w", encoding="utf-8") as file:
        file.writelines(json.dumps(record) + "\n" for record in records)
    os.replace(temporary, path)
    return records, len(rejected)


def moved_note(path: str | Path, moved: int) -> str:
    """The one line that says how many unreadable lines :func:`repair_records` moved, and where."""
    lines = "line" if moved == 1 else "lines"
    return (f"{path}: moved {moved} unreadable {lines} (not a sweep record) to "
            f"{rejected_path(path)}; their runs run again")
