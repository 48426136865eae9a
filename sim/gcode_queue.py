"""The simulated firmware's input side, as Marlin's ``GCodeQueue``: bytes in, lines queued, each line checked
(line number first, then checksum) before it runs; ``M112`` acts on arrival (the emergency parser).

:class:`GcodeQueue` is mixed into :class:`sim.firmware.Firmware`, whose state it reads and whose commands it runs.
"""

from __future__ import annotations

import logging
import re

from sim.board_state import BoardState
from sim.lines import clean, parse_envelope, parse_words

log = logging.getLogger(__name__)

_EMERGENCY = re.compile(r"^\s*(?:N\s*-?\d+\s*)?M112(?!\d)")


class GcodeQueue:
    """Receives the host's bytes (:meth:`receive`), queues and checks lines, and hands each to ``_command``."""

    def receive(self, data: bytes) -> None:
        """Bytes from the host, at the clock's current time. Bytes that arrive while booting are lost."""
        if self.state in (BoardState.OFF, BoardState.BOOTING):
            return
        for b in data:
            if b in (10, 13):
                line = self._partial.decode("latin-1")
                self._partial.clear()
                self._line_in(line)
            else:
                self._partial.append(b)

    def _line_in(self, line: str) -> None:
        if _EMERGENCY.match(line):
            self.kill()
            return
        if not clean(line):
            return
        self._rx.append(line)
        self._idle_since = None
        self._kick()

    def _kick(self) -> None:
        if self._processing or not self._rx or self.state in (BoardState.OFF, BoardState.BOOTING):
            return
        self._processing = True
        t = max(self.now(), self._stall_until) + self.config.line_latency_s
        self._at(t, self._process_next)

    def _done(self) -> None:
        self._processing = False
        self._idle_since = self.now()
        self._kick()

    def _process_next(self) -> None:
        if self.now() < self._stall_until:  # a timed stall began after this line was scheduled
            self._at(self._stall_until, self._process_next)
            return
        raw = self._rx.popleft()
        self.lines_received += 1
        hit = self.faults.for_line(self.lines_received)
        if "reset" in hit:
            self.reset("fault")
            return
        if "fatal" in hit and self.state is BoardState.RUNNING:
            self.fatal()
            return
        if "disconnect" in hit:
            self._on_disconnect()
        if "stall" in hit:
            self._stall_until = self.now() + hit.pop("stall")
            self._at(self._stall_until, lambda: self._execute(raw, hit))
            return
        self._execute(raw, hit)

    # ---------------------------------------------------------------- line checks

    def _line_error(self, template: str, env, resend_ok: bool = True) -> None:
        d = self.dialect
        if template:  # Smoothieware asks for the line with its resend request alone
            self._emit(template.format(last=self.last_n, expected=self.last_n + 1, got=env.number))
        self._emit(d.resend.format(n=self.last_n + 1))
        if resend_ok and d.resend_ok:
            self._emit(self._ok_line(None))
        self._rx.clear()
        self._done()

    def _execute(self, raw: str, hit: dict) -> None:
        text = clean(raw)
        env = parse_envelope(text)
        d = self.dialect
        if self.state is BoardState.KILLED:  # dead to the world: no line checks, no errors, only M999 is heard
            if parse_words(env.command)[0] != "M999":
                return self._done()
            if env.number is not None:
                self.last_n = env.number
            return self._command(env.command, env.number, hit)
        if d.line_check == "marlin":
            if env.number is not None:
                if env.number != self.last_n + 1 and not env.is_m110:
                    return self._line_error(d.err_line, env)
                if env.given is None:
                    return self._line_error(d.err_no_checksum, env)
                if not env.checksum_ok or "checksum" in hit:
                    return self._line_error(d.err_checksum, env)
                if "resend_no_ok" in hit:
                    return self._line_error(d.err_checksum, env, resend_ok=False)
                self.last_n = env.number
            elif env.given is not None:
                return self._line_error(d.err_no_line, env)
        elif d.line_check == "checksum_drop":
            if env.given is not None and (not env.checksum_ok or "checksum" in hit or "resend_no_ok" in hit):
                log.debug("reprap drops %r (bad checksum)", text)
                return self._done()
            if env.number is not None:
                self.last_n = env.number
        self._command(env.command, env.number if env.number is not None and d.line_check != "none" else None, hit)
