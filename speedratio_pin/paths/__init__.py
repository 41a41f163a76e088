"""Path types: what a :class:`~speedratio_pin.paths.task.Task` follows (paper Sec. 3).

A task's rigid-body path is a position curve and an orientation curve, each an object with
``derivatives(σ, m)`` (the :class:`Curve` and :class:`Orientation` protocols):

- position curves (:mod:`.curves`): :class:`Line`, :class:`Helix`, :class:`Circle`;
- orientations (:mod:`.orientations`): :class:`ConstantOrientation`, :class:`AxisRotation`;
- rigid-body paths (:mod:`.rigid_body`), which hand out both: :class:`ScrewMotion`,
  :class:`WaypointPath`.

A new path type is one class with that method, in a file of its own; a Task takes it as it
is. To name it in task files as well, register a builder with
:func:`speedratio_pin.taskfiles.paths.path_type` (``tests/paths/test_extension_path.py``
shows both).
The local geometry of a path (Frenet-Serret frame, arc-length derivatives) is
:mod:`speedratio_pin.maths.geometry`, which works on any path's derivatives.

May import: the base modules and :mod:`..maths` (a path knows no robot).
"""

from .curves import Circle, Helix, Line
from .orientations import AxisRotation, ConstantOrientation, smoothstep_derivatives
from .protocols import Curve, Orientation
from .rigid_body import ScrewMotion, WaypointPath

__all__ = [
    "Curve",
    "Orientation",
    "Line",
    "Helix",
    "Circle",
    "ConstantOrientation",
    "AxisRotation",
    "ScrewMotion",
    "WaypointPath",
    "smoothstep_derivatives",
]
