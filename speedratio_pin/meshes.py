"""Where a URDF's mesh files may come from: its package roots, and nowhere else.

A ``package://PKG/rest`` URI is resolved against the folders of the package PKG:

- example-robot-data's share folder for ``package://example-robot-data/...``;
- the nearest folder above the URDF that is named PKG (a URDF inside its own package);
- ``PKG`` in, or named by, a folder of ``ROS_PACKAGE_PATH`` or of the folders the caller gives.

A plain or ``file://`` path is resolved relative to the URDF and accepted only inside the
URDF's own package root (the nearest folder above it with a ``package.xml``, else the folder
above the URDF's) or a given folder. A name that leaves its root (``..``) is refused. A mesh
not found there is skipped, and the viewer says so.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable
from pathlib import Path

from .exceptions import ModelError

__all__ = ["resolve_mesh", "package_folders"]


def _inside(path: Path, root: Path) -> bool:
    try:
        path.resolve().relative_to(root.resolve())
    except (ValueError, OSError):
        return False
    return True


def _search_folders(folders: Iterable) -> list[Path]:
    ros = [p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    return [Path(p) for p in [*ros, *folders]]


def package_folders(package: str, urdf_path: Path, folders: Iterable = ()) -> list[Path]:
    """The folders that ``package://package/...`` may name, most specific first."""
    out = []
    if package == "example-robot-data":
        from .named_robots import example_robot_data_dir

        with contextlib.suppress(ModelError):
            out.append(example_robot_data_dir().parent)
    out += [p for p in [urdf_path.parent, *urdf_path.parent.parents] if p.name == package][:1]
    for folder in _search_folders(folders):
        if folder.name == package:
            out.append(folder)
        elif (folder / package).is_dir():
            out.append(folder / package)
    return out


def _package_root(urdf_path: Path) -> Path:
    for folder in [urdf_path.parent, *urdf_path.parent.parents][:4]:
        if (folder / "package.xml").is_file():
            return folder
    return urdf_path.parent.parent


def resolve_mesh(filename: str, urdf_path: Path, folders: Iterable = ()) -> Path | None:
    """The mesh file a URDF names, inside its package roots; None when there is none."""
    folders = list(folders)
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        for base in package_folders(package, urdf_path, folders):
            candidate = base / rest
            if _inside(candidate, base) and candidate.is_file():
                return candidate
        return None
    path = Path(filename[len("file://") :] if filename.startswith("file://") else filename)
    path = path if path.is_absolute() else urdf_path.parent / path
    roots = [_package_root(urdf_path), *_search_folders(folders)]
    if any(_inside(path, root) for root in roots) and path.is_file():
        return path
    return None
