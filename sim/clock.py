"""Clocks with an event queue: the virtual one makes a 40-minute print run in seconds.

Both clocks offer what a host needs (``monotonic()``, ``time()``, ``sleep(s)``) and what the simulated firmware
needs (``call_at(t, fn)``, ``cancel(handle)``, ``next_event_time()``, ``run_due()``).

:class:`VirtualClock` is a discrete-event simulation: time stands still until somebody advances it. It advances
only in ``sleep(s)`` (by exactly ``s``), in ``advance_to(t)``, and in a simulated port's ``read`` (to the next
event or to the read's deadline, whichever comes first). Events run in time order, ties in scheduling order,
and while an event runs ``monotonic()`` is that event's time. See docs/sim.md for the contract.

:class:`RealClock` is wall time; its queue runs when its owner calls ``run_due()`` (the pty server's loop or a
port read). An event that runs late still reports its scheduled time through ``event_time()``, so the ledger
of a real-time run carries the times things were due, not the times the loop got round to them.
"""

from __future__ import annotations

import heapq
import itertools
import threading
import time as _time
from typing import Callable

from sim.errors import SimError

__all__ = ["VirtualClock", "RealClock", "EventHandle"]


class EventHandle:
    """A scheduled call; pass it to ``cancel``."""

    __slots__ = ("t", "seq", "fn", "cancelled")

    def __init__(self, t: float, seq: int, fn: Callable[[], None]):
        self.t, self.seq, self.fn, self.cancelled = t, seq, fn, False

    def __lt__(self, other: "EventHandle") -> bool:
        return (self.t, self.seq) < (other.t, other.seq)


class _EventQueue:
    """Time-ordered callbacks; shared by both clocks. Re-entrant lock: callbacks may schedule and cancel."""

    def __init__(self):
        self._heap: list[EventHandle] = []
        self._seq = itertools.count()
        self._running: list[float] = []
        self.lock = threading.RLock()

    def call_at(self, t: float, fn: Callable[[], None]) -> EventHandle:
        with self.lock:
            ev = EventHandle(float(t), next(self._seq), fn)
            heapq.heappush(self._heap, ev)
            return ev

    def cancel(self, ev: EventHandle | None) -> None:
        if ev is not None:
            ev.cancelled = True

    def next_event_time(self) -> float | None:
        with self.lock:
            while self._heap and self._heap[0].cancelled:
                heapq.heappop(self._heap)
            return self._heap[0].t if self._heap else None

    def pop_due(self, t: float) -> EventHandle | None:
        with self.lock:
            nxt = self.next_event_time()
            if nxt is None or nxt > t:
                return None
            return heapq.heappop(self._heap)

    def run(self, ev: EventHandle) -> None:
        self._running.append(ev.t)
        try:
            ev.fn()
        finally:
            self._running.pop()

    def running_time(self) -> float | None:
        return self._running[-1] if self._running else None


class VirtualClock:
    """Simulated time in seconds, starting at ``start_s``; ``time()`` is ``epoch_s + monotonic()``.

    Parameters
    ----------
    start_s : float
        The initial ``monotonic()`` reading.
    epoch_s : float
        The wall-clock time (seconds since 1970) that ``monotonic() == 0`` maps to; fixed so runs are repeatable.
    """

    is_virtual = True

    def __init__(self, start_s: float = 0.0, epoch_s: float = 1_767_225_600.0):  # 2026-01-01T00:00:00Z
        self._now = float(start_s)
        self._epoch = float(epoch_s)
        self._q = _EventQueue()

    @property
    def lock(self) -> threading.RLock:
        return self._q.lock

    def monotonic(self) -> float:
        return self._now

    def time(self) -> float:
        return self._epoch + self._now

    def event_time(self) -> float:
        """The time the firmware should stamp on what it does now (equal to ``monotonic()`` here)."""
        return self._now

    def sleep(self, seconds: float) -> None:
        """Advance time by exactly ``seconds``, running every event due on the way.

        Raises
        ------
        ValueError
            If ``seconds`` is negative (as ``time.sleep`` does).
        """
        if seconds < 0:
            raise ValueError("sleep length must be non-negative")
        self.advance_to(self._now + seconds)

    def call_at(self, t: float, fn: Callable[[], None]) -> EventHandle:
        """Run ``fn()`` when time reaches ``t`` (at once, on the next advance, if ``t`` is already past)."""
        return self._q.call_at(max(t, self._now), fn)

    def call_later(self, delay_s: float, fn: Callable[[], None]) -> EventHandle:
        return self.call_at(self._now + delay_s, fn)

    def cancel(self, handle: EventHandle | None) -> None:
        self._q.cancel(handle)

    def next_event_time(self) -> float | None:
        return self._q.next_event_time()

    def run_due(self) -> None:
        """Run the events due at the current time without advancing it."""
        self.advance_to(self._now)

    def advance_to(self, t: float) -> None:
        """Run every event with time <= ``t`` in order, then set the time to ``t`` (never backwards)."""
        with self._q.lock:
            while True:
                ev = self._q.pop_due(t)
                if ev is None:
                    break
                self._now = max(self._now, ev.t)
                self._q.run(ev)
            self._now = max(self._now, t)

    def wait_until(self, ready: Callable[[], bool], deadline: float | None) -> bool:
        """Advance event by event until ``ready()`` or ``deadline``; True if ready.

        With ``deadline=None`` and nothing scheduled, nothing could ever make ``ready()`` true.

        Raises
        ------
        SimError
            If ``deadline`` is None and the event queue is empty while not ready: a host read with
            ``timeout=None`` that real hardware would leave hanging forever.
        """
        with self._q.lock:
            while True:
                self.run_due()
                if ready():
                    return True
                if deadline is not None and self._now >= deadline:
                    return False
                nxt = self.next_event_time()
                if nxt is None and deadline is None:
                    raise SimError("a read with timeout=None would block forever: the simulated printer has "
                                   "nothing left to do or say (set a timeout on the port)")
                target = deadline if nxt is None else (nxt if deadline is None else min(nxt, deadline))
                self.advance_to(target)


class RealClock:
    """Wall time (``time.monotonic`` from the clock's creation, ``time.time``, ``time.sleep``), optionally sped
    up, with the same event queue.

    ``sleep`` really sleeps and runs no events: whoever owns the simulated port runs them (``run_due``).
    """

    is_virtual = False

    def __init__(self, scale: float = 1.0):
        """``monotonic()`` counts seconds since this clock was made, ``scale`` times faster than wall time
        (``scale=10`` lets a pty test's moves and dwells take a tenth of their nominal time)."""
        if not scale > 0:
            raise SimError(f"RealClock scale must be positive, got {scale!r}")
        self.scale = float(scale)
        self._origin = _time.monotonic()
        self._q = _EventQueue()

    @property
    def lock(self) -> threading.RLock:
        return self._q.lock

    def monotonic(self) -> float:
        return (_time.monotonic() - self._origin) * self.scale

    def time(self) -> float:
        return _time.time()

    def sleep(self, seconds: float) -> None:
        if seconds < 0:
            raise ValueError("sleep length must be non-negative")
        _time.sleep(seconds / self.scale)

    def event_time(self) -> float:
        """Inside an event: the time it was due; outside: now."""
        t = self._q.running_time()
        return self.monotonic() if t is None else t

    def call_at(self, t: float, fn: Callable[[], None]) -> EventHandle:
        return self._q.call_at(t, fn)

    def call_later(self, delay_s: float, fn: Callable[[], None]) -> EventHandle:
        return self.call_at(self.event_time() + delay_s, fn)

    def cancel(self, handle: EventHandle | None) -> None:
        self._q.cancel(handle)

    def next_event_time(self) -> float | None:
        return self._q.next_event_time()

    def run_due(self) -> None:
        with self._q.lock:
            while True:
                ev = self._q.pop_due(self.monotonic())
                if ev is None:
                    return
                self._q.run(ev)

    def wait_until(self, ready: Callable[[], bool], deadline: float | None, poll_s: float = 0.005) -> bool:
        """Sleep in short steps, running due events, until ``ready()`` or ``deadline`` (monotonic seconds)."""
        while True:
            self.run_due()
            if ready():
                return True
            now = self.monotonic()
            if deadline is not None and now >= deadline:
                return False
            nxt = self.next_event_time()
            wake = min(x for x in (nxt, deadline, now + poll_s) if x is not None)
            _time.sleep(max(0.0, min(wake - now, poll_s)) / self.scale)
