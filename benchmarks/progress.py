"""A progress bar on stderr: tqdm when installed, else a plain text bar."""

from __future__ import annotations

import sys

__all__ = ["Progress"]


class Progress:
    """Counts work units; draws nothing when ``enabled`` is False."""

    def __init__(self, total: int, desc: str = "bench", enabled: bool = True):
        self.total, self.done, self.desc, self.enabled = max(total, 1), 0, desc, enabled
        self._bar = None
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                tqdm = None
            if tqdm is not None:
                self._bar = tqdm(total=self.total, desc=desc, file=sys.stderr, leave=False)

    def set(self, desc: str) -> None:
        """Change the label."""
        self.desc = desc
        if self._bar is not None:
            self._bar.set_description(desc)

    def tick(self, n: int = 1) -> None:
        """Advance by ``n`` units."""
        self.done += n
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(n)
            return
        width = 30
        filled = int(width * min(self.done, self.total) / self.total)
        bar = "#" * filled + "." * (width - filled)
        sys.stderr.write(f"\r{self.desc[:28]:<28} [{bar}] {self.done}/{self.total}")
        sys.stderr.flush()

    def close(self) -> None:
        """Remove the bar."""
        if self._bar is not None:
            self._bar.close()
        elif self.enabled:
            sys.stderr.write("\r" + " " * 80 + "\r")
            sys.stderr.flush()
