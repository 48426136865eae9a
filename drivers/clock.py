"""The clock the drivers read and wait on, injected so that tests and dry runs use a virtual one.

Anything with ``monotonic() -> float`` (seconds) and ``sleep(seconds)`` will do; the simulator's virtual clock has the
same two methods, so a 40-minute print runs in seconds against it and no test ever calls :func:`time.sleep`.
"""

from __future__ import annotations

import time
from typing import Protocol, runtime_checkable


@runtime_checkable
class Clock(Protocol):
    """A monotonic clock in seconds that can also wait."""

    def monotonic(self) -> float: ...

    def sleep(self, seconds: float) -> None: ...


class RealClock:
    """The wall clock: :func:`time.monotonic` and :func:`time.sleep`."""

    def monotonic(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)
