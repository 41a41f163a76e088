"""numba's on-disk cache of the kernels: kept consistent with the stage sources, rebuilt if corrupt.

**Stale entries.** numba keys a cached function on its own source file only (its content hash):
after an edit of ``solves.py`` alone, the cached ``step_kernel`` of ``step.py`` would still
load, with the old ``solves`` compiled into it, and run stale code without a word. So before
the kernels are imported, :func:`drop_stale` hashes every kernel source of this subpackage
(all but :data:`PYTHON_ONLY`, the Python-side modules) and, in
every location numba may cache them in (:func:`cache_locations`) whose recorded hash differs,
deletes the cached kernels (``*.nbi``, ``*.nbc``); numba then compiles them again.

**Corrupt entries.** An index or data file that does not unpickle (a disk error, a truncated
copy, garbage) made numba raise ``UnpicklingError`` (or ``EOFError``, ``ValueError``, ...) at
every load, so every ``Tracker()`` failed until the cache was deleted by hand. The kernels' cache
is a :class:`RebuildingCache` instead (:func:`cached_jit`): an entry that does not load is
deleted and compiled again, with one :class:`~speedratio_pin.exceptions.KernelCacheWarning`.
"""

from __future__ import annotations

import glob
import hashlib
import os
import warnings
from pathlib import Path

import numba
from numba.core import config
from numba.core.caching import FunctionCache, UserProvidedCacheLocator
from numba.core.registry import CPUDispatcher
from numba.misc.appdirs import AppDirs

from ..exceptions import KernelCacheWarning

__all__ = [
    "PYTHON_ONLY", "RebuildingCache", "StageDispatcher", "cache_locations", "cached_jit",
    "drop_stale", "sources_digest",
]

HERE = Path(os.path.abspath(os.path.dirname(__file__)))  # as numba sees it (not resolved)
STAMP = "kernel-sources.sha256"
_warned = [False]  # one KernelCacheWarning per process


#: The modules of this subpackage numba compiles nothing from (no jitted function, no constant
#: a kernel reads): an edit of one of them, or an upgrade that changes only them, keeps the
#: cache (a test checks that they hold no jitted code).
PYTHON_ONLY = frozenset({"__init__.py", "cache.py", "fast.py", "kernels.py", "lazy.py",
                         "parameters.py"})  # fmt: skip


def sources_digest(folder: Path = HERE) -> str:
    """SHA-256 of the kernels' ``*.py`` files of ``folder`` (not :data:`PYTHON_ONLY`), by name."""
    digest = hashlib.sha256()
    for path in sorted(folder.glob("*.py")):
        if path.name in PYTHON_ONLY:
            continue
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def cache_locations(folder: Path = HERE) -> list[Path]:
    """The directories numba may cache ``folder``'s functions in, in the order it tries them.

    numba's locators (``numba.core.caching``, ``CacheImpl._locator_classes``) take the first
    that is writable: ``UserProvidedCacheLocator`` (``$NUMBA_CACHE_DIR/<name>_<sha1 of the
    folder's path>``, when set), ``InTreeCacheLocator`` (the ``__pycache__`` next to the
    sources) and ``UserWideCacheLocator`` (numba's user cache directory, e.g.
    ``~/.cache/numba``, with the same subpath). The IPython and zip locators do not apply to
    files on disk; locators of ``NUMBA_CACHE_LOCATOR_CLASSES`` are not known here.
    """
    subpath = UserProvidedCacheLocator.get_suitable_cache_subpath(str(folder / "layout.py"))
    user_wide = Path(AppDirs(appname="numba", appauthor=False).user_cache_dir) / subpath
    cache_dir = getattr(config, "CACHE_DIR", "")  # NUMBA_CACHE_DIR (set by numba's config)
    given = [Path(cache_dir) / subpath] if cache_dir else []
    return [*given, folder / "__pycache__", user_wide]


def drop_stale(folder: Path = HERE) -> bool:
    """Delete the kernels cached from other sources, in every location; True if it did.

    Each location that exists is checked (one not in use now may be used later: with
    ``NUMBA_CACHE_DIR`` unset again, or ``__pycache__`` read-only); the first writable one, the
    one numba uses, is created if need be and records the sources' hash.
    """
    digest, dropped, in_use = sources_digest(folder), False, False
    for location in cache_locations(folder):
        usable, stale = _drop_stale_in(location, digest, create=not in_use)
        in_use, dropped = in_use or usable, dropped or stale
    return dropped


def _drop_stale_in(location: Path, digest: str, create: bool) -> tuple[bool, bool]:
    """(writable, dropped): one location's check; a location that is not writable is skipped."""
    if not create and not location.is_dir():
        return False, False
    stamp = location / STAMP
    try:
        if stamp.read_text() == digest:
            return True, False
    except OSError:
        pass
    try:
        location.mkdir(parents=True, exist_ok=True)
        stale = list(location.glob("*.nb[ic]"))
        for path in stale:
            path.unlink()
        stamp.write_text(digest)
    except OSError:  # not writable: numba does not cache there either
        return False, False
    return True, bool(stale)


class RebuildingCache(FunctionCache):
    """numba's ``FunctionCache`` that takes an entry it cannot load as a miss.

    The function's index and data files are deleted (numba writes new ones after compiling)
    and one :class:`KernelCacheWarning` per process says so.
    """

    def load_overload(self, sig, target_context):  # noqa: D102
        try:
            return super().load_overload(sig, target_context)
        except Exception as exc:  # noqa: BLE001 (whatever a corrupt pickle raises)
            self._drop_entries(exc)
            return None

    def _drop_entries(self, exc: Exception) -> None:
        base = self._impl.filename_base
        pattern = os.path.join(glob.escape(self.cache_path), glob.escape(base) + ".*.nbc")
        paths = [os.path.join(self.cache_path, base + ".nbi"), *glob.glob(pattern)]
        for path in paths:
            try:
                os.unlink(path)
            except OSError:
                pass
        if not _warned[0]:
            _warned[0] = True
            warnings.warn(
                f"speedratio-pin's compiled-kernel cache in {self.cache_path} was corrupt "
                f"({type(exc).__name__}: {exc}); its bad entries were deleted and the kernels "
                "are compiled again",
                KernelCacheWarning,
                stacklevel=2,
            )


class StageDispatcher(CPUDispatcher):
    """The dispatcher of a kernel stage compiled without numba's Python wrapper.

    Compiled code calls it as any jitted function; a call from Python raises ``TypeError``
    (numba would call a null entry point: the process would crash).
    """

    def __call__(self, *args, **kwargs):
        """Refuse: a stage has no Python entry point."""
        raise TypeError(
            f"{self.py_func.__qualname__} is a stage of the compiled step, compiled without a "
            "Python wrapper: call it from jitted code (or its .py_func)"
        )


def cached_jit(python: bool = True, **options):
    """``numba.njit(cache=True, **options)`` whose dispatchers cache in a RebuildingCache.

    ``python=False``: no Python wrapper and no cfunc wrapper (``no_cpython_wrapper``,
    ``no_cfunc_wrapper``), a :class:`StageDispatcher`: less to compile for a function that only
    compiled code calls.
    """
    if not python:
        options = dict(options, no_cpython_wrapper=True, no_cfunc_wrapper=True)
    decorator = numba.njit(cache=True, **options)

    def jit(function):
        if numba.config.DISABLE_JIT:  # NUMBA_DISABLE_JIT=1: the plain function, no cache
            return decorator(function)
        if python:
            dispatcher = decorator(function)
        else:
            dispatcher = StageDispatcher(py_func=function, locals={},
                                         targetoptions=dict(options, nopython=True))  # fmt: skip
        dispatcher._cache = RebuildingCache(dispatcher.py_func)
        return dispatcher

    return jit
