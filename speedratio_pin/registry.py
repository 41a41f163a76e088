"""A small name → entry registry: the named robots, the scenarios, the task-file path types.

Each is one :class:`Registry` instance in the module that owns the kind
(:data:`speedratio_pin.model.named_robots.ROBOTS`, :data:`speedratio_pin.sim.scenarios.SCENARIOS`,
:data:`speedratio_pin.taskfiles.paths.PATH_TYPES`), used by the package, the command line and the
benchmarks alike, so that a name is spelled in one place. An unknown name raises the kind's
error with the registered names as its choices.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Generic, TypeVar, overload

from .checks import short
from .exceptions import SpeedRatioError

__all__ = ["Registry"]

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries of one kind by name, in registration order.

    Args:
        kind: what an entry is, for error messages ("robot", "scenario", "path type").
        error: the :class:`SpeedRatioError` subclass an unknown name raises.
    """

    def __init__(self, kind: str, error: type[SpeedRatioError]):
        self.kind = kind
        self.error = error
        self._entries: dict[str, T] = {}

    @overload
    def register(self, name: str) -> Callable[[T], T]: ...

    @overload
    def register(self, name: str, entry: T) -> T: ...

    def register(self, name, entry=None):
        """Register ``entry`` under ``name``; without ``entry``, a decorator that does.

        Raises:
            SpeedRatioError: ``name`` is not a non-empty string, or is taken (the kind's error).
        """
        if not isinstance(name, str) or not name:
            raise self.error(
                f"a {self.kind} name must be a non-empty string, got {short(name)}", name
            )
        if name in self._entries:
            raise self.error(f"{self.kind} {short(name)} is already registered", name, self.names())

        def add(value: T) -> T:
            self._entries[name] = value
            return value

        return add if entry is None else add(entry)

    def unregister(self, name: str) -> T:
        """Remove ``name`` and return its entry (a test's own entries, for instance).

        Raises:
            SpeedRatioError: ``name`` is not registered (the kind's error, with the names).
        """
        entry = self.get(name)
        del self._entries[name]
        return entry

    def get(self, name: str) -> T:
        """The entry registered under ``name``.

        Raises:
            SpeedRatioError: ``name`` is not registered (the kind's error, listing the names).
        """
        try:
            return self._entries[name]
        except (KeyError, TypeError):  # TypeError: an unhashable name
            raise self.error(f"unknown {self.kind} {short(name)}", name, self.names()) from None

    def names(self) -> list[str]:
        """The registered names, in registration order."""
        return list(self._entries)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._entries))

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self._entries)})"
