"""A compiled (numba) hot path for :meth:`Tracker.step` (issue 14): :mod:`.kernels`, :mod:`.fast`.

``CompiledTracker`` is a drop-in :class:`~speedratio_pin.Tracker` whose common steps run in one
compiled kernel around a single Pinocchio call; ``FastStep`` is the hook for ``Tracker.step``.

May import: every layer up to :mod:`..control`, whose tracker it plugs into (the
tracker never imports it: :func:`..control.tracker.register_fast_step`).
"""

from .cache import drop_stale

drop_stale()  # before the kernels load: a cache compiled from other stage sources goes
from .fast import CompiledTracker, FastStep, unsupported  # noqa: E402

__all__ = ["CompiledTracker", "FastStep", "unsupported"]
