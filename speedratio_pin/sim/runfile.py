"""Run files: a :class:`~.simulate.Run` saved as a compressed ``.npz``, read back exactly.

Arrays are stored as they are; joint names as strings; the settings (``meta``) as JSON, so
that only plain values (numbers, strings, lists, dicts) are written, and everything written is
read back.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import MISSING, fields
from pathlib import Path

import numpy as np

from ..checks import short, short_path
from ..exceptions import RunFileError, RunFileTypeError

__all__ = ["RunFile", "plain_json"]


def plain_json(value):
    """``value`` with numpy scalars and arrays, paths and tuples made plain JSON values."""
    if isinstance(value, dict):
        return {str(k): plain_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain_json(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


class RunFile:
    """Mix-in: ``save`` and ``load`` for a dataclass of arrays, ``joint_names`` and ``meta``."""

    def save(self, path: str | Path) -> Path:
        """Write the run as a compressed ``.npz`` file; return its path.

        Raises:
            RunFileError: the file cannot be written (the folder is missing or read-only).
        """
        path = Path(path)
        arrays = {
            f.name: getattr(self, f.name)
            for f in fields(self)  # type: ignore[arg-type]
            if f.name not in ("joint_names", "meta") and f.metadata.get("saved", True)
        }
        meta = json.dumps(plain_json(self.meta))  # type: ignore[attr-defined]
        try:
            np.savez_compressed(
                path,
                **arrays,
                joint_names=np.array(self.joint_names, dtype=str),  # type: ignore[attr-defined]
                meta=np.array(meta),
            )
        except OSError as exc:
            raise RunFileError(f"cannot write run file {str(path)!r}: {exc}", str(path)) from exc
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load(cls, path: str | Path):
        """Read a run written by :meth:`save`.

        Raises:
            RunFileTypeError: ``path`` is not a str or a Path.
            RunFileError: the path is not a file, or the file is not a run file (missing or
                unknown fields, a corrupt archive, a meta that is not a JSON table).
        """
        if not isinstance(path, (str, Path)):
            raise RunFileTypeError(f"run file path must be a str or Path, got {short(path)}", path)
        path = Path(path)
        if not path.is_file():
            raise RunFileError(f"run file not found: {short_path(path)}", str(path))
        try:
            with np.load(path, allow_pickle=False) as archive:
                values = {k: archive[k] for k in archive.files}
            return cls(**_checked_fields(cls, values, path))
        except RunFileError:
            raise
        except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as exc:
            raise RunFileError(
                f"{short_path(path)} is not a speedratio-pin run file ({str(exc)[:200]})",
                str(path),
            ) from exc
        except RecursionError as exc:  # meta nested too deeply for the JSON reader
            raise RunFileError(
                f"{short_path(path)} is not a speedratio-pin run file (its meta nests too deeply)",
                str(path),
            ) from exc


def _checked_fields(cls, values: dict, path: Path) -> dict:
    """The arrays of a run file as the dataclass's fields: none missing, none unknown."""
    names = [f.name for f in fields(cls)]
    required = [
        f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING
    ]
    missing = sorted(set(required) - set(values))
    if missing:
        raise KeyError(f"missing {', '.join(missing)}")
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise RunFileError(
            f"run file {short_path(path)} has unknown fields "
            f"{', '.join(short(k) for k in unknown[:5])} (from another program, or a newer "
            "version?)",
            unknown,
            names,
        )
    values["joint_names"] = [str(n) for n in values["joint_names"]]
    meta = json.loads(str(values["meta"]))
    if not isinstance(meta, dict):
        raise ValueError("meta is not a table")
    values["meta"] = meta
    return values
