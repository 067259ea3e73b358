"""A dependency-free progress bar with an ETA, on stderr."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


def _clock(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f"{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Progress:
    """Counts finished items; redraws one line on a terminal, else prints a line every 10%."""

    def __init__(self, total: int, label: str = "trials", stream=None, enabled: bool = True):
        self.total = max(1, total)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.done = 0
        self.start = time.monotonic()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_decile = -1

    def line(self) -> str:
        elapsed = time.monotonic() - self.start
        frac = self.done / self.total
        eta = elapsed / frac * (1 - frac) if self.done else float("nan")
        bar = "#" * int(frac * 30)
        eta_txt = _clock(eta) if self.done else "?"
        return f"{self.label} {self.done}/{self.total} [{bar:<30}] {frac:4.0%} elapsed {_clock(elapsed)} ETA {eta_txt}"

    def update(self, n: int = 1) -> None:
        self.done += n
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r" + self.line())
            self.stream.flush()
        else:
            decile = int(10 * self.done / self.total)
            if decile != self._last_decile:
                self._last_decile = decile
                self.stream.write(self.line() + "\n")
                self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()
