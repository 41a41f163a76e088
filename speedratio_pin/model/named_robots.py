"""Named robots: the URDFs shipped with speedratio-pin and the arms of example-robot-data.

One registry, :data:`ROBOTS`, maps a name to a :class:`NamedRobot` (where its URDF is, and
its default tip link).
:meth:`Robot.from_example(name) <speedratio_pin.model.robot.Robot.from_example>`,
task files (``robot = "ur5"``), the command line and the benchmarks all read it::

    from speedratio_pin import named_robots

    named_robots.names()                 # ['sixr', 'spatial3r', 'ur5', ...]
    named_robots.get("ur5").urdf_path()  # the URDF file
    named_robots.register("my_arm", named_robots.NamedRobot("/path/arm.urdf", "tool0", "file"))
"""

from __future__ import annotations

import importlib.metadata
import importlib.resources
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import ModelError
from ..registry import Registry

__all__ = [
    "NamedRobot",
    "ROBOTS",
    "ROBOTS_DIR",
    "SOURCES",
    "example_robot_data_dir",
    "get",
    "names",
    "register",
    "urdf_path",
]

#: Where a named robot's ``urdf`` is relative to: this package's URDFs, example-robot-data's
#: ``robots/`` folder, or nothing (a path as it is).
SOURCES = ("speedratio-pin", "example-robot-data", "file")


def _robots_dir() -> Path:
    """The shipped URDFs: package data ``speedratio_pin.robots`` (the repository's robots/)."""
    try:
        return Path(str(importlib.resources.files("speedratio_pin.robots")))
    except ModuleNotFoundError:  # a source checkout whose editable install predates the mapping
        return Path(__file__).resolve().parents[2] / "robots"


#: Directory of the URDFs shipped with speedratio-pin (the paper's 6R and 3R).
ROBOTS_DIR = _robots_dir()


def example_robot_data_dir() -> Path:
    """The ``robots/`` folder of the installed example-robot-data, found from its file list.

    Raises:
        ModelError: example-robot-data is not installed, or has no ``robots/`` folder.
    """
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
            return Path(str(dist.locate_file(root)))
    raise ModelError("cannot locate the robots/ folder of example-robot-data")  # pragma: no cover


@dataclass(frozen=True)
class NamedRobot:
    """A robot known by name.

    Attributes:
        urdf: its URDF, relative to the folder of ``source``.
        tip: the default tip link.
        source: one of :data:`SOURCES`.
    """

    urdf: str
    tip: str
    source: str = "example-robot-data"

    def __post_init__(self):
        if self.source not in SOURCES:
            raise ModelError(f"unknown robot source {self.source!r}", self.source, list(SOURCES))

    def urdf_path(self) -> Path:
        """The URDF file.

        Raises:
            ModelError: the source is example-robot-data and it is not installed.
        """
        if self.source == "speedratio-pin":
            return ROBOTS_DIR / self.urdf
        if self.source == "example-robot-data":
            return example_robot_data_dir() / self.urdf
        return Path(self.urdf)


#: The named robots, by name.
ROBOTS: Registry[NamedRobot] = Registry("robot", ModelError)
for _name, _robot in {
    "sixr": NamedRobot("sixr.urdf", "wrist", "speedratio-pin"),
    "spatial3r": NamedRobot("spatial3r.urdf", "wrist", "speedratio-pin"),
    "ur5": NamedRobot("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur3": NamedRobot("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur10": NamedRobot("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "panda": NamedRobot("panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    "xarm7": NamedRobot("xarm_description/urdf/xarm7.urdf", "link_eef"),
    "kinova": NamedRobot("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
}.items():
    ROBOTS.register(_name, _robot)

#: The registered names (:meth:`.Registry.names`).
names = ROBOTS.names
#: The :class:`NamedRobot` of a name; a :class:`ModelError` lists the names.
get = ROBOTS.get
#: Register a :class:`NamedRobot` under a new name.
register = ROBOTS.register


def urdf_path(name: str) -> Path:
    """Path of the URDF of a named robot.

    Raises:
        ModelError: an unknown name (listing the names), or example-robot-data missing.
    """
    return get(name).urdf_path()
