"""Former home of the rigid-body paths, now :mod:`speedratio_pin.paths`.

Kept so that ``speedratio_pin.poses.ScrewMotion`` (and the other names the README uses) still
import; new code imports from :mod:`speedratio_pin.paths`.
"""

from .paths import AxisRotation, ScrewMotion, WaypointPath, smoothstep_derivatives

__all__ = ["AxisRotation", "ScrewMotion", "WaypointPath", "smoothstep_derivatives"]
