"""A stdlib progress bar with ETA for the campaign CLI (writes to a stream, normally stderr)."""

from __future__ import annotations

import time
from typing import TextIO

__all__ = ["ProgressBar", "format_duration"]


def format_duration(seconds: float) -> str:
    """``"1h02m"``, ``"3m07s"`` or ``"42s"``."""
    seconds = max(0, int(round(seconds)))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    if h:
        return f"{h}h{m:02d}m"
    if m:
        return f"{m}m{s:02d}s"
    return f"{s}s"


class ProgressBar:
    """Call ``update(done, failed)`` after each completion; ``close()`` at the end.

    The ETA extrapolates the rate of cases finished *in this run* (resumed cases do not count).
    On a terminal the line is redrawn in place; otherwise a line is written at most every
    `min_interval_s` seconds (and at the end), so logs stay short.
    """

    def __init__(self, total: int, *, initial_done: int = 0, stream: TextIO, width: int = 30,
                 min_interval_s: float = 10.0, label: str = "cases"):
        self.total = total
        self.initial_done = initial_done
        self.stream = stream
        self.width = width
        self.label = label
        self.min_interval_s = min_interval_s
        self._tty = bool(getattr(stream, "isatty", lambda: False)())
        self._t0 = time.monotonic()
        self._last_write = -float("inf")
        self._done = initial_done
        self._failed = 0

    def update(self, done: int, failed: int = 0) -> None:
        self._done, self._failed = done, failed
        now = time.monotonic()
        if self._tty or now - self._last_write >= self.min_interval_s or done + failed >= self.total:
            self._write(now)

    def render(self, now: float | None = None) -> str:
        """The bar text, e.g. ``[#########.....] 330/663 cases  1 failed  4m10s elapsed  ETA 4m12s``."""
        now = time.monotonic() if now is None else now
        finished = self._done + self._failed
        frac = finished / self.total if self.total else 1.0
        n_hash = int(round(frac * self.width))
        elapsed = now - self._t0
        new = finished - self.initial_done
        remaining = self.total - finished
        if remaining == 0:
            eta = "done"
        elif new > 0:
            eta = "ETA " + format_duration(elapsed / new * remaining)
        else:
            eta = "ETA --"
        failed = f"  {self._failed} failed" if self._failed else ""
        return (f"[{'#' * n_hash}{'.' * (self.width - n_hash)}] {self._done}/{self.total} {self.label}{failed}"
                f"  {format_duration(elapsed)} elapsed  {eta}")

    def _write(self, now: float) -> None:
        self._last_write = now
        if self._tty:
            self.stream.write("\r" + self.render(now) + "\033[K")
        else:
            self.stream.write(self.render(now) + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self._tty:
            self.stream.write("\n")
            self.stream.flush()
