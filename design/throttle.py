"""Progress lines at a steady pace: a step's line when it is due, and any line once enough time has passed.

The solvers report through a ``progress(stage, fraction, detail)`` callback (the CLI's progress line). A finisher
whose steps take long on a big mesh must still say something every few seconds; one whose steps are quick must
not flood the line. :class:`Throttled` passes a line on when the caller marks it due (every fifth step, say) or
when ``every_s`` seconds have passed since the last line it passed on.
"""

from __future__ import annotations

import time
from typing import Callable

# a phase reports at least this often (seconds) while it runs, on any mesh
REPORT_EVERY_S = 5.0


class Throttled:
    """``Throttled(progress, stage)(detail, due=False)``: ``progress(stage, None, detail)`` when due or when
    ``every_s`` seconds have passed since the last line passed on (``clock`` gives seconds). With no
    ``progress`` it does nothing."""

    def __init__(self, progress: Callable | None, stage: str, every_s: float = REPORT_EVERY_S,
                 clock: Callable[[], float] = time.perf_counter):
        self.progress, self.stage, self.every_s, self.clock = progress, stage, every_s, clock
        self.last_s = clock()

    def __call__(self, detail: str, due: bool = False, fraction: float | None = None) -> None:
        if self.progress is None:
            return
        now = self.clock()
        if due or now - self.last_s >= self.every_s:
            self.progress(self.stage, fraction, detail)
            self.last_s = now
