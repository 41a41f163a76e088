"""Step diagnostics made on first access: a compiled step's ``info`` and its ``coordination``.

:class:`LazyStepInfo` and :class:`LazyCoordination` are a :class:`~speedratio_pin.StepInfo` and
a :class:`~speedratio_pin.Coordination` (``isinstance`` holds) whose array fields are views of the
step's one output array, made when first read: a step that nobody inspects builds none of them.
Attribute access, indexing, iteration, unpacking, ``len``, ``==``, ``_asdict``, ``_replace`` and
pickling behave as on the plain named tuples (pickling and ``_replace`` give plain ones).

Each holds its sources in its own tuple slots (no instance dict; one C-level construction per
step), the last slot a one-element list that caches the materialized plain tuple.
"""

from __future__ import annotations

from typing import cast

from ..control.commands import Status, StepInfo
from ..method.coordination import Coordination
from ..method.singular import Singularity

_NONSINGULAR = Singularity.NONSINGULAR  # the only class a compiled step has
_EXACT = Status.EXACT

__all__ = ["LazyCoordination", "LazyStepInfo", "lazy_info"]

_get = tuple.__getitem__
_new = tuple.__new__


class _Lazy:
    """The tuple protocol of a named tuple, by delegation to its materialized value."""

    __slots__ = ()

    def __iter__(self):
        return iter(self.materialize())

    def __len__(self):
        return len(self.materialize())

    def __getitem__(self, index):
        return self.materialize()[index]

    def __eq__(self, other):
        other = other.materialize() if isinstance(other, _Lazy) else other
        return self.materialize() == other

    def __ne__(self, other):
        return not self == other

    def __hash__(self):
        return hash(self.materialize())

    def __repr__(self):
        return repr(self.materialize())

    def __reduce__(self):
        value = self.materialize()
        return type(value), tuple(value)

    def __getnewargs__(self):
        return tuple(self.materialize())

    def _asdict(self):
        return self.materialize()._asdict()

    def _replace(self, **changes):
        return self.materialize()._replace(**changes)


def _view(out, entry):
    start, stop, shape = entry
    return out[start:stop].reshape(shape)


class LazyCoordination(_Lazy, Coordination):
    """A :class:`Coordination` whose arrays are views of the step's output made on access.

    Slots: (out, layout of n, u, s, curve, residual, stacked, lead, cache).
    """

    __slots__ = ()

    def materialize(self) -> Coordination:
        """The plain :class:`Coordination` (made once)."""
        cache = _get(self, 3)
        if cache[0] is None:
            out, (n, u, s, curve, residual, stacked), lead = (
                _get(self, 0),
                _get(self, 1),
                _get(self, 2),
            )
            cache[0] = _new(Coordination, (
                _view(out, n), _view(out, u), _view(out, s), _view(out, curve), False,
                out[residual[0] : residual[1]], lead, _view(out, stacked), False,
            ))  # fmt: skip
        return cache[0]

    lead = property(lambda self: _get(self, 2))
    singular = property(lambda self: False)
    deficient = property(lambda self: False)
    n = property(lambda self: self.materialize()[0])
    u = property(lambda self: self.materialize()[1])
    s = property(lambda self: self.materialize()[2])
    curve = property(lambda self: self.materialize()[3])
    residual = property(lambda self: self.materialize()[5])
    stacked = property(lambda self: self.materialize()[7])


class LazyStepInfo(_Lazy, StepInfo):
    """A :class:`StepInfo` whose scalars are at hand and whose arrays are made on access.

    Slots: (lead, temporal point, τ, delay, ν, out, layout, coordination layout, cache).
    """

    __slots__ = ()

    @property
    def coordination(self) -> LazyCoordination:
        """The step's :class:`LazyCoordination` (made on first access)."""
        cache = cast(list, _get(self, 8))
        if cache[1] is None:
            cache[1] = _new(LazyCoordination, (_get(self, 5), _get(self, 7), _get(self, 0), [None]))
        return cache[1]

    def materialize(self) -> StepInfo:
        """The plain :class:`StepInfo` (made once; its coordination stays lazy)."""
        cache = cast(list, _get(self, 8))
        if cache[0] is None:
            parts: tuple = _get(self, slice(0, 7))
            lead, point, tau, delay, nu, out, (errors, rates_e, rates) = parts
            cache[0] = _new(StepInfo, (
                lead, _NONSINGULAR, False, _view(out, errors), _view(out, rates_e),
                self.coordination, out[rates[0] : rates[1]], False, point, False, tau, delay,
                nu, "", _EXACT, 0.0,
            ))  # fmt: skip
        return cache[0]

    lead = property(lambda self: _get(self, 0))
    singularity = property(lambda self: _NONSINGULAR)
    singular = property(lambda self: False)
    saturated = property(lambda self: False)
    temporal_point = property(lambda self: _get(self, 1))
    dwell = property(lambda self: False)
    task_time = property(lambda self: _get(self, 2))
    delay = property(lambda self: _get(self, 3))
    clock_rate = property(lambda self: _get(self, 4))
    binding = property(lambda self: "")
    status = property(lambda self: _EXACT)  # the compiled step runs the exact common step
    deviation = property(lambda self: 0.0)
    errors = property(lambda self: self.materialize()[3])
    error_rates = property(lambda self: self.materialize()[4])
    lead_rates = property(lambda self: self.materialize()[6])


def lazy_info(lead, point, tau, delay, nu, out, layout, coordination_layout) -> LazyStepInfo:
    """A :class:`LazyStepInfo` of one compiled step."""
    return _new(
        LazyStepInfo, (lead, point, tau, delay, nu, out, layout, coordination_layout, [None, None])
    )
