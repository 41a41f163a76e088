"""The progress of a sweep on stderr: a tqdm bar when tqdm is installed, else plain lines."""

from __future__ import annotations

import sys
import time

__all__ = ["PlainProgress", "progress_bar"]


class PlainProgress:
    """``done / total runs`` on stderr, at most every ``every`` seconds and when closed."""

    def __init__(self, total: int, done: int = 0, every: float = 5.0, file=None):
        self.total, self.done, self.every = total, done, every
        self.file = file or sys.stderr
        self._start = self._shown = time.perf_counter()

    def update(self, count: int = 1) -> None:
        """Count ``count`` more finished runs."""
        self.done += count
        if time.perf_counter() - self._shown >= self.every:
            self._show()

    def close(self) -> None:
        """Show the final count."""
        self._show()

    def _show(self) -> None:
        self._shown = time.perf_counter()
        print(f"{self.done} / {self.total} runs ({self._shown - self._start:.0f} s)",
              file=self.file, flush=True)  # fmt: skip


def progress_bar(total: int, done: int):
    """A tqdm bar of ``total`` runs from ``done``, or a :class:`PlainProgress` without tqdm."""
    try:
        from tqdm import tqdm
    except ImportError:
        return PlainProgress(total, done)
    return tqdm(total=total, initial=done, unit="run", file=sys.stderr, smoothing=0.05)
