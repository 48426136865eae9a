"""A progress line on stderr for long work: the CLI passes one of these as a callback to the solvers."""

from __future__ import annotations

import sys
import time


class Progress:
    """Callable ``(stage: str, fraction: float | None, detail: str)`` that redraws one line on stderr."""

    def __init__(self, stream=None, enabled: bool = True):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self._tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last = ""

    def __call__(self, stage: str, fraction: float | None = None, detail: str = "") -> None:
        if not self.enabled:
            return
        pct = f" {100 * fraction:5.1f}%" if fraction is not None else ""
        line = f"[{time.perf_counter() - self.t0:7.1f}s] {stage}{pct} {detail}".rstrip()
        if self._tty:
            self.stream.write("\r\033[K" + line)
        elif line != self._last:
            self.stream.write(line + "\n")
        self._last = line
        self.stream.flush()

    def done(self) -> None:
        if self.enabled and self._tty:
            self.stream.write("\n")
            self.stream.flush()
