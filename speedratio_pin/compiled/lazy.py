"""Step diagnostics made on first access: a compiled step's ``info`` and its ``coordination``.

:class:`LazyStepInfo` and :class:`LazyCoordination` are a :class:`~speedratio_pin.StepInfo` and
a :class:`~speedratio_pin.Coordination` (``isinstance`` holds) whose array fields are views of the
step's one output array, made when first read: a step that nobody inspects builds none of them.
Attribute access, indexing, iteration, unpacking, ``==``, ``_asdict``, ``_replace`` and pickling
behave as on the plain named tuples (pickling and ``_replace`` give plain ones).
"""

from __future__ import annotations

from ..commands import StepInfo
from ..coordination import Coordination

__all__ = ["LazyCoordination", "LazyStepInfo"]


def _field(index: int):
    return property(lambda self: self.materialize()[index])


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

    def _asdict(self):
        return self.materialize()._asdict()

    def _replace(self, **changes):
        return self.materialize()._replace(**changes)


class LazyCoordination(_Lazy, Coordination):
    """A :class:`Coordination` whose arrays are views of ``out`` made on first access."""

    def __new__(cls, out, layout, lead: int):
        """The step's output array, the (start, stop, shape) of each array field, the lead."""
        self = tuple.__new__(cls, ())
        self._source, self._value = (out, layout, lead), None
        return self

    def materialize(self) -> Coordination:
        """The plain :class:`Coordination` (made once)."""
        if self._value is None:
            out, (n, u, s, curve, residual, stacked), lead = self._source
            self._value = tuple.__new__(Coordination, (
                out[n[0] : n[1]].reshape(n[2]), out[u[0] : u[1]].reshape(u[2]),
                out[s[0] : s[1]].reshape(s[2]), out[curve[0] : curve[1]].reshape(curve[2]),
                False, out[residual[0] : residual[1]], lead,
                out[stacked[0] : stacked[1]].reshape(stacked[2]), False,
            ))  # fmt: skip
        return self._value

    @property
    def lead(self) -> int:
        """Index of the leading joint."""
        return self._source[2]

    singular = property(lambda self: False)
    deficient = property(lambda self: False)


for _i, _name in enumerate(Coordination._fields):
    if _name not in ("lead", "singular", "deficient"):
        setattr(LazyCoordination, _name, _field(_i))


class LazyStepInfo(_Lazy, StepInfo):
    """A :class:`StepInfo` whose scalars are at hand and whose arrays are made on access."""

    def __new__(cls, scalars: tuple, out, layout, coordination_layout):
        """(lead, name, point, τ, delay, ν), the output array, the layouts of both."""
        self = tuple.__new__(cls, ())
        self._scalars, self._value, self._coordination = scalars, None, None
        self._source = (out, layout, coordination_layout)
        return self

    @property
    def coordination(self) -> LazyCoordination:
        """The step's :class:`LazyCoordination` (made on first access)."""
        if self._coordination is None:
            out, _, layout = self._source
            self._coordination = LazyCoordination(out, layout, self._scalars[0])
        return self._coordination

    def materialize(self) -> StepInfo:
        """The plain :class:`StepInfo` (made once; its coordination stays lazy)."""
        if self._value is None:
            (lead, name, point, tau, delay, nu) = self._scalars
            out, (errors, rates_e, rates), _ = self._source
            coordination = self.coordination
            self._value = tuple.__new__(StepInfo, (
                lead, name, "nonsingular", False, out[errors[0] : errors[1]].reshape(errors[2]),
                out[rates_e[0] : rates_e[1]].reshape(rates_e[2]), coordination,
                out[rates[0] : rates[1]], False, point, False, tau, delay, nu, "",
            ))  # fmt: skip
        return self._value

    lead = property(lambda self: self._scalars[0])
    lead_name = property(lambda self: self._scalars[1])
    singularity = property(lambda self: "nonsingular")
    singular = property(lambda self: False)
    saturated = property(lambda self: False)
    temporal_point = property(lambda self: self._scalars[2])
    dwell = property(lambda self: False)
    task_time = property(lambda self: self._scalars[3])
    delay = property(lambda self: self._scalars[4])
    clock_rate = property(lambda self: self._scalars[5])
    binding = property(lambda self: "")
    errors = _field(StepInfo._fields.index("errors"))
    error_rates = _field(StepInfo._fields.index("error_rates"))
    lead_rates = _field(StepInfo._fields.index("lead_rates"))
