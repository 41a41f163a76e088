"""Where a URDF's mesh files may come from: its package roots, and nowhere else.

A URDF's *own package root* is the nearest folder holding a ``package.xml``, searching up
from the URDF's folder (at most :data:`PACKAGE_SEARCH_DEPTH` folders), or the URDF's own
folder when there is none. A filesystem root (``/``) is never a package root. The other roots
are the ones the caller names: the folders given (``mesh_folders`` of the viewer) and those of
``ROS_PACKAGE_PATH``, and example-robot-data's share folder for its own robots.

A ``package://PKG/rest`` URI is resolved against, in this order:

- example-robot-data's share folder for ``package://example-robot-data/...``;
- the URDF's own package root, when PKG is its name (the folder's name or the ``<name>`` of
  its ``package.xml``);
- ``PKG`` in, or named by, a folder of ``ROS_PACKAGE_PATH`` or of the folders given.

A folder above the URDF that merely happens to be named PKG is not a root. A plain or
``file://`` path is resolved relative to the URDF and accepted only inside the URDF's own
package root or a given (or ``ROS_PACKAGE_PATH``) folder.

A mesh whose path leaves its root, by ``..`` or by a symbolic link that points outside, is
refused like a missing one: :func:`resolve_mesh` returns None, and the viewer skips the mesh
with a warning and draws a placeholder box (so a replay of a hostile URDF never embeds a file
from elsewhere on the disk).
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Iterable
from pathlib import Path

from ..exceptions import ModelError

__all__ = ["resolve_mesh", "package_folders", "package_root", "PACKAGE_SEARCH_DEPTH"]

#: Folders searched for a ``package.xml``: the URDF's and this many minus one above it.
PACKAGE_SEARCH_DEPTH = 4


def _inside(path: Path, root: Path) -> bool:
    """True when ``path``, symbolic links followed, lies inside ``root``."""
    try:
        path.resolve().relative_to(root.resolve())
    except (ValueError, OSError, RuntimeError):  # (RuntimeError: a symlink loop)
        return False
    return True


def _search_folders(folders: Iterable) -> list[Path]:
    ros = [p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    return [Path(p) for p in [*ros, *folders]]


def package_root(urdf_path: Path) -> Path | None:
    """The URDF's own package root (module docstring); None if it would be a filesystem root."""
    folder = Path(os.path.abspath(urdf_path)).parent
    for above in [folder, *folder.parents][:PACKAGE_SEARCH_DEPTH]:
        if (above / "package.xml").is_file():
            folder = above
            break
    return None if folder == Path(folder.anchor) else folder


def _package_names(root: Path) -> set[str]:
    """The names a package root answers to: its folder's, and its package.xml's ``<name>``."""
    names = {root.name}
    with contextlib.suppress(OSError):
        with (root / "package.xml").open("rb") as file:
            text = file.read(65536).decode("utf-8", "replace")
        found = re.search(r"<name>\s*([^<\s]+)\s*</name>", text)
        if found:
            names.add(found.group(1))
    return names


def package_folders(package: str, urdf_path: Path, folders: Iterable = ()) -> list[Path]:
    """The folders that ``package://package/...`` may name, most specific first."""
    out = []
    if package == "example-robot-data":
        from ..model.named_robots import example_robot_data_dir

        with contextlib.suppress(ModelError):
            out.append(example_robot_data_dir().parent)
    own = package_root(urdf_path)
    if own is not None and package in _package_names(own):
        out.append(own)
    for folder in _search_folders(folders):
        if folder.name == package:
            out.append(folder)
        elif (folder / package).is_dir():
            out.append(folder / package)
    return out


def resolve_mesh(filename: str, urdf_path: Path, folders: Iterable = ()) -> Path | None:
    """The mesh file a URDF names, inside its package roots; None when there is none there.

    None also for a path that leaves its root (``..``, a symbolic link pointing outside).
    """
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
    own = package_root(urdf_path)
    roots = [*([own] if own is not None else []), *_search_folders(folders)]
    if any(_inside(path, root) for root in roots) and path.is_file():
        return path
    return None
