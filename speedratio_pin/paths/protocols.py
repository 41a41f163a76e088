"""The two protocols every path type implements: a position curve and an orientation curve.

A :class:`~speedratio_pin.paths.task.Task` needs nothing else from a path: its σ-derivatives, to any
order the tracker asks for (3 per step, more for higher coordination orders). Any class with
the method below is a path type; nothing has to be subclassed or registered for a
:class:`~speedratio_pin.paths.task.Task` (task files name their path types in
:mod:`speedratio_pin.taskfiles.paths`).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Curve", "Orientation"]


@runtime_checkable
class Curve(Protocol):
    """A position curve R(σ) with analytic derivatives [m per unit of σ^k]."""

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        """(m+1, 3) rows d^kR/dσ^k at σ, k = 0..m (row 0 is R(σ) itself)."""
        ...


@runtime_checkable
class Orientation(Protocol):
    """An orientation curve R(σ) ∈ SO(3) with analytic derivatives."""

    def derivatives(self, sigma: float, m: int) -> np.ndarray:
        """(m+1, 3, 3) rows d^kR/dσ^k at σ, k = 0..m (row 0 is the rotation itself)."""
        ...
