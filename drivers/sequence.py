"""A burst of lines the board finishes on its own (an exposure's light-on, dwell and light-off), acknowledged in
order while the host watches it."""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from drivers import gcode
from drivers.errors import PrinterError
from drivers.exchange import Exchange
from drivers.gcode import Kind, Reply
from drivers.link import Response, State

if TYPE_CHECKING:
    from drivers.client import GcodeClient

log = logging.getLogger(__name__)


class Sequence(Exchange):
    """A burst of lines on the wire (:meth:`GcodeClient.sequence`), acknowledged in order, that the host may
    watch line by line: :meth:`acknowledged` says which lines have their ``ok``, :meth:`wait` reads replies
    until all have, or until the host has something else to do (show a frame, check for an abort).
    """

    def __init__(self, client: GcodeClient, numbers: list[int], response: Response, deadline_s: float):
        super().__init__(client, numbers[-1], response, deadline_s, None)
        self.numbers = tuple(numbers)
        self.outstanding = list(numbers)
        self.complete = False  # every line acknowledged, the client idle again
        self.answered = False  # an ok came for a line of the burst: the board is alive and talking

    def ack_through(self, k: int, direct: bool = True) -> None:
        before = len(self.outstanding)
        super().ack_through(k, direct)
        if direct and len(self.outstanding) < before:
            self.answered = True

    def on_ok(self, reply: Reply, text: str, now: float) -> None:
        if self.latest_probe_out() is None and gcode.parse_temperatures(reply.payload):
            # An M105 answer with no probe of ours out: a late one from before the burst. Taken for the
            # light-on's ok it would show the mask before the light is on.
            self.c.stats.stale_oks += 1
            log.warning("a late M105 answer (%r) before the burst's oks: skipped as stale", text)
            return
        super().on_ok(reply, text, now)

    HANDLERS = {**Exchange.HANDLERS, Kind.OK: on_ok, Kind.ERROR_AS_OK: on_ok}

    def on_silence(self, now: float) -> None:
        # Plain oks name no line: one lost anywhere in the burst shows as the last line's missing. Once any of
        # the burst's oks came, the probe budget doubles, as it does for a command once its own ok is in.
        own = self.heard_own_ok
        self.heard_own_ok = own or self.answered
        try:
            super().on_silence(now)
        finally:
            self.heard_own_ok = own

    def acknowledged(self, k: int) -> bool:
        """Whether the ``k``-th line of the burst (0-based) has been acknowledged (and is not to be sent again)."""
        n = self.numbers[k]
        return n not in self.outstanding and n not in self.replay

    def waited_for(self) -> str:
        return f"the burst N{self.numbers[0]}..N{self.numbers[-1]}"

    def wait(self, until=None, *, by_s: float | None = None) -> bool:
        """Read replies until every line is acknowledged (True), or until ``until()`` is true, or the clock
        reaches ``by_s``, first (False).

        ``until`` is called before each read (about every ``port.timeout``); it may raise to leave the wait
        (an abort), and a later :meth:`wait` carries on where this one stopped. With ``by_s``, reads are cut
        short so that the wait ends at that clock time, not up to a port timeout later.

        Raises
        ------
        PrinterTimeout, BoardReset, PrinterHalted, ResendLoop, PortError, PrinterError
            As :meth:`GcodeClient.command` does (the client has then failed).
        """
        c = self.c
        port = c.io.port
        base = getattr(port, "timeout", None)

        def stop() -> bool:
            if until is not None and until():
                return True
            if by_s is None:
                return False
            left = by_s - self.clock.monotonic()
            if left <= 0:
                return True
            if base:
                port.timeout = min(base, left)
            return False
        try:
            self.run(stop)
        except PrinterError as exc:
            if c.state is not State.FAILED:
                c._fail(exc)
            raise
        finally:
            if by_s is not None and base:
                port.timeout = base
        if not self.finished():
            return False
        self.complete = True
        c.state = State.IDLE
        self.response.elapsed_s = self.clock.monotonic() - self.start
        if self.response.errors:
            raise c._fail(PrinterError(f"the firmware answered {self.response.command!r} with "
                                       f"{self.response.errors[0]!r}"))
        return True
