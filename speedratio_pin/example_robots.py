"""Named robots: the URDFs shipped with speedratio-pin and the arms of example-robot-data."""

from __future__ import annotations

import importlib.metadata
import importlib.resources
from pathlib import Path

from .exceptions import ModelError

__all__ = ["example_robot_path", "EXAMPLE_ROBOTS", "ROBOTS_DIR"]


def _robots_dir() -> Path:
    """The shipped URDFs: package data ``speedratio_pin.robots`` (the repository's robots/)."""
    try:
        return Path(str(importlib.resources.files("speedratio_pin.robots")))
    except ModuleNotFoundError:  # a source checkout whose editable install predates the mapping
        return Path(__file__).resolve().parent.parent / "robots"


#: Directory of the URDFs shipped with speedratio-pin (the paper's 6R and 3R).
ROBOTS_DIR = _robots_dir()

#: Named robots: (path relative to example-robot-data's ``robots/`` or ours, default tip link).
EXAMPLE_ROBOTS: dict[str, tuple[str, str]] = {
    "sixr": ("speedratio-pin:sixr.urdf", "wrist"),
    "spatial3r": ("speedratio-pin:spatial3r.urdf", "wrist"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_eef"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
}


def _example_robot_data_dir() -> Path:
    """The ``robots/`` folder of the installed example-robot-data, found from its file list."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:  # pragma: no cover
        raise ModelError(
            "example-robot-data is not installed (pip install example-robot-data)"
        ) from exc
    for file in dist.files or ():
        parts = Path(file).parts
        if "example-robot-data" in parts and "robots" in parts:
            root = Path(*parts[: parts.index("robots") + 1])
            return Path(dist.locate_file(root))
    raise ModelError("cannot locate the robots/ folder of example-robot-data")  # pragma: no cover


def example_robot_path(name: str) -> Path:
    """Path of the URDF of a named robot (:data:`EXAMPLE_ROBOTS`)."""
    if name not in EXAMPLE_ROBOTS:
        raise ModelError(f"unknown example robot {name!r}", name, sorted(EXAMPLE_ROBOTS))
    relative, _ = EXAMPLE_ROBOTS[name]
    if relative.startswith("speedratio-pin:"):
        return ROBOTS_DIR / relative.split(":", 1)[1]
    return _example_robot_data_dir() / relative
