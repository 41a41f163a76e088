"""numba's on-disk cache of the kernels, kept consistent with the stage sources.

numba keys a cached function on its own source file only (its modification time and size):
after an edit of ``solves.py`` alone, the cached ``step_kernel`` of ``step.py`` would still
load, with the old ``solves`` compiled into it, and run stale code without a word. So before
the kernels are imported, :func:`drop_stale` hashes every source of this subpackage and, when
the hash differs from the one recorded with the cache, deletes the cached kernels (``*.nbi``,
``*.nbc``); numba then compiles them again. A read-only install keeps its cache elsewhere
(numba's user cache directory), where an upgrade, which rewrites every file, invalidates all.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["drop_stale", "sources_digest"]

HERE = Path(__file__).resolve().parent
STAMP = "kernel-sources.sha256"


def sources_digest(folder: Path = HERE) -> str:
    """SHA-256 of every ``*.py`` file of ``folder``, in name order (names included)."""
    digest = hashlib.sha256()
    for path in sorted(folder.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def drop_stale(folder: Path = HERE) -> bool:
    """Delete ``folder/__pycache__``'s cached kernels if the sources changed; True if it did."""
    cache = folder / "__pycache__"
    stamp = cache / STAMP
    digest = sources_digest(folder)
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    try:
        dropped = list(cache.glob("*.nb[ic]"))
        for path in dropped:
            path.unlink()
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only install: numba caches in its user directory instead
        return False
    return bool(dropped)
