"""Optional dependencies: which extra installs a module, and a typed error when it is missing.

``speedratio-pin sweep`` and ``campaign`` on a Dask cluster need the ``[sweep]`` extra
(dask[distributed]); tqdm draws their progress bar when it is installed (a plain progress line
otherwise); the benchmarks need the ``[bench]`` extra. :func:`require` imports such a module
or raises a :class:`~.exceptions.DependencyError` with the one-line install hint.
"""

from __future__ import annotations

import importlib

from .exceptions import DependencyError

__all__ = ["EXTRAS", "install_hint", "require"]

#: The extra that installs each optional top-level module.
EXTRAS = {"dask": "sweep", "distributed": "sweep", "tqdm": "sweep", "pink": "bench",
          "daqp": "bench"}  # fmt: skip


def install_hint(module: str | None) -> str | None:
    """The install command of the extra that provides ``module`` (None: not an optional one)."""
    extra = EXTRAS.get((module or "").split(".")[0])
    return f'pip install "speedratio-pin[{extra}]"' if extra else None


def require(module: str, note: str = ""):
    """``module``, imported.

    Raises:
        DependencyError: it is not installed: the install command, then ``note``.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        hint = install_hint(module) or f"pip install {module.split('.')[0]}"
        raise DependencyError(f"{module} is not installed: {hint}" + (f" ({note})" if note
                              else ""), module) from exc  # fmt: skip
