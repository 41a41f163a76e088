"""Former name of :mod:`speedratio_pin.paper` (and of :class:`~speedratio_pin.scenarios.Scenario`).

Kept so that ``from speedratio_pin.example import Scenario, paper_example`` still works while
callers move to :mod:`speedratio_pin.scenarios` and :mod:`speedratio_pin.paper`.
"""

from .paper import LAMINA_OFFSETS, THETA0_DEG, paper_example
from .scenarios import Scenario

__all__ = ["Scenario", "paper_example", "LAMINA_OFFSETS", "THETA0_DEG"]
