"""Text lines over a serial port: what the G-code client writes and reads, and the run's serial log of both."""

from __future__ import annotations

import logging

from drivers.errors import PortError

log = logging.getLogger(__name__)


class LineIO:
    """Lines over a pyserial port (anything with ``readline``, ``write``, ``timeout``).

    Every line written or read goes to ``transcript`` (``">"`` or ``"<"``, the text, the clock time); pyserial's
    silent ``b''`` on a read timeout becomes None, and the timeout is waited out on the clock when the port did
    not pass it (a virtual clock need not move while the host blocks on a port).

    Parameters
    ----------
    port
        An open port.
    clock : Clock
    transcript : callable(direction: str, text: str, t: float) or None
    """

    def __init__(self, port, clock, transcript=None):
        self.port = port
        self.clock = clock
        self.transcript = transcript
        self._partial = b""
        self._last_heard: tuple[str, float | None] = ("", None)

    def replace_port(self, port) -> None:
        """Go on over ``port`` (the same printer, opened again); a line half read on the old one is dropped."""
        self.port = port
        self._partial = b""

    def write(self, lines: list[str], *, what: str, flush: bool = True) -> None:
        """Write ``lines`` (without line ends) in one write, then flush the port (unless ``flush`` is False: a
        flush waits for a hung device).

        Raises
        ------
        PortError
            ``serial write failed (<why>) while <what>``.
        """
        try:
            self.port.write("".join(line + "\n" for line in lines).encode("ascii"))
            port_flush = getattr(self.port, "flush", None)
            if flush and port_flush:
                port_flush()
        except Exception as exc:  # noqa: BLE001 - SerialException, OSError, write timeouts
            raise PortError(f"serial write failed ({exc}) while {what}") from None
        now = self.clock.monotonic()
        for line in lines:
            if self.transcript:
                self.transcript(">", line, now)
            log.debug("> %s", line)

    def read_line(self) -> str | None:
        """One line, stripped, or None when the port's timeout passed first.

        Raises
        ------
        PortError
            If the port fails (the cable went).
        """
        before = self.clock.monotonic()
        timeout = getattr(self.port, "timeout", None) or 0.05
        try:
            chunk = self.port.readline()
        except Exception as exc:  # noqa: BLE001 - SerialException, OSError when the cable goes
            raise PortError(f"serial read failed ({exc}); last heard {self.heard()}") from None
        if chunk:
            self._partial += chunk
        if not self._partial.endswith(b"\n"):
            if not chunk:
                rest = timeout - (self.clock.monotonic() - before)
                if rest > 0:
                    self.clock.sleep(rest)
            return None
        raw, self._partial = self._partial, b""
        text = raw.decode("ascii", errors="replace").strip()
        now = self.clock.monotonic()
        self._last_heard = (text, now)
        if self.transcript:
            self.transcript("<", text, now)
        log.debug("< %s", text)
        return text

    def heard(self) -> str:
        """The last line read and how long ago, for messages."""
        text, t = self._last_heard
        if t is None:
            return "nothing yet"
        return f"{text!r} {self.clock.monotonic() - t:.1f} s ago"
