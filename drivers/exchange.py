"""The state machine of one command on the wire (:class:`Exchange`): a handler for each kind of reply.

:class:`drivers.client.GcodeClient` sends a command and runs its exchange until every line sent for it is
acknowledged; :class:`drivers.sequence.Sequence` is the same for a burst of lines.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from drivers import gcode
from drivers.errors import BoardReset, PrinterError, PrinterHalted, PrinterTimeout, ResendLoop
from drivers.gcode import Kind, Reply
from drivers.link import Response, State

if TYPE_CHECKING:
    from drivers.client import GcodeClient

log = logging.getLogger(__name__)


class Exchange:
    """The state machine of one command on the wire, from its first transmission to its last acknowledgement.

    ``outstanding`` holds the lines on the wire not yet acknowledged, oldest first: normally just ``number``; also
    the ``M105`` probes sent once the deadline passed. After a ``Resend: r`` the lines from ``r`` on are replayed
    one at a time from ``replay``. Each reply kind has its handler; :meth:`run` returns when nothing is
    outstanding and the answer the command expects has come, and raises the client's errors otherwise.

    Where the answer stands is the firmware's choice, and the rules read it in every order without being told:

    - before the ``ok`` (Marlin's ``M114``): the data line is kept, the ``ok`` ends the command;
    - on the ``ok`` line (``ok T:21.3 /0.0``, ``ok C: X:0.0000 ...``): the ``ok``'s payload is the answer;
    - after the ``ok`` (``ok`` then ``FIRMWARE_NAME:...``): the ``ok`` acknowledges the line, the answer is awaited
      until the deadline, and the line must then stay quiet for ``data_grace_s`` (trailing ``Cap:`` lines join
      the answer). An ``ok`` in that window is the command's own, which makes the first a stale one (a late
      acknowledgement of an earlier line, the order a firmware that answers first would give): it is consumed,
      never left to acknowledge the next command early.

    The ``M105`` probe is recognised by its temperatures in the same three places: an ``ok`` that carries them,
    an ``ok`` that follows them, or an ``ok`` that they follow (then a second ``ok`` may come right behind, and is
    the probe's). A numbered ``ok`` (ADVANCED_OK ``ok N12``, Repetier ``ok 12``) names the line it acknowledges.
    """

    def __init__(self, client: GcodeClient, number: int, response: Response, deadline_s: float, expect):
        self.c = client
        self.clock = client.clock
        self.number = number
        self.response = response
        self.deadline_s = deadline_s
        self.expect = expect
        self.start = self.clock.monotonic()
        self.deadline = self.start + deadline_s
        self.outstanding = [number]
        self.numbers: tuple[int, ...] | None = None  # a burst's lines (Sequence), sent and resent at once
        self.replay: list[int] = []
        self.probe_lines: list[int] = []
        self.resend_to: int | None = None  # set by Resend:, served on the trailing ok
        self.resend_hint: int | None = None  # set by a line error, in case no Resend: follows it
        self.resend_at = 0.0
        self.resend_counts: dict[int, int] = {}
        self.seen_expected = expect is None
        self.gave_up = False  # the deadline passed after the ok, without the expected answer
        self.trailing_until: float | None = None  # an answer came after its ok: the end of its quiet window
        self.heard_own_ok = False
        self.own_ok_tentative = False  # the line's ok came while a probe was out: it may have been the probe's
        self.probe_answered = False  # the latest probe's temperatures came before any ok: the next ok is its own
        self.oks_since_probe = 0  # oks taken since the latest probe was sent
        self.retransmits = 0

    # ------------------------------------------------------------ helpers
    def what(self) -> str:
        return f"line N{self.number} {self.c._history.get(self.number, '?')!r}"

    def last(self) -> int:
        return max([self.number] + self.probe_lines)

    def send(self, n: int) -> None:
        self.c._transmit(n)
        if n == self.number:
            self.response.sent_s = self.clock.monotonic()
        self.outstanding.append(n)
        self.c.state = State.PROBING if self.probe_lines else State.AWAITING_OK

    def new_line(self, command: str) -> int:
        n = self.c._next
        self.c._next += 1
        self.c._remember(n, command)
        return n

    def ack_through(self, k: int, direct: bool = True) -> None:
        while self.outstanding and self.outstanding[0] <= k:
            if self.outstanding.pop(0) == self.number and direct and k == self.number:
                self.heard_own_ok = True

    def on_wire(self) -> bool:
        return bool(self.outstanding or self.replay)

    def finished(self) -> bool:
        return (not self.on_wire() and (self.seen_expected or self.gave_up) and self.trailing_until is None)

    def after_ack(self, now: float) -> None:
        if self.replay and not self.outstanding:
            self.send(self.replay.pop(0))
        elif not self.on_wire() and not self.finished():
            self.c.state = State.AWAITING_DATA

    def latest_probe_out(self) -> int | None:
        probe = self.probe_lines[-1] if self.probe_lines else None
        return probe if probe is not None and probe in self.outstanding else None

    def waited_for(self) -> str:
        """What is waited for, in messages."""
        return self.what()

    def serve_resend(self, r: int) -> None:
        """Send the lines from ``r`` on again: one at a time (a :class:`drivers.sequence.Sequence`, its burst at
        once, as the first time)."""
        first = self.number if self.numbers is None else self.numbers[0]
        if r < first - 1:
            # Lines before the previous one were acknowledged and ran: asking for them again means the firmware
            # lost its line count, as a board that reset without saying 'start' does. Replaying them would run
            # them twice.
            raise BoardReset(f"the firmware asked for line {r} again while waiting for {self.waited_for()}: it "
                             "lost its line count (a reset without 'start'?); its position and state are lost; the "
                             "job cannot continue")
        last = self.last()
        self.ack_through(r - 1, direct=False)  # the firmware has everything before r
        self.outstanding.clear()
        self.replay[:] = list(range(r, last + 1))
        while self.replay:
            self.send(self.replay.pop(0))
            if self.numbers is None:
                break  # one line at a time: the next goes when this one is acknowledged

    # ------------------------------------------------------------ the loop
    def run(self, until=None) -> None:
        while not self.finished():
            if until is not None and until():
                return  # asked to stop early (Sequence.wait); the exchange can be run on later
            text = self.c._read_line()
            now = self.clock.monotonic()
            if text is None:
                self.on_silence(now)
                continue
            reply = gcode.parse_reply(text)
            handler = self.HANDLERS.get(reply.kind, Exchange.on_data)
            handler(self, reply, text, now)
        if not self.heard_own_ok and self.probe_lines:
            self.c.stats.lost_oks_recovered += 1
            log.warning("recovered a lost ok of %s with M105", self.what())

    def on_silence(self, now: float) -> None:
        c = self.c
        if self.resend_to is not None and now - self.resend_at >= c.options.resend_grace_s:
            log.warning("no ok after Resend: %d; resending anyway (old firmware quirk)", self.resend_to)
            target, self.resend_to = self.resend_to, None
            self.serve_resend(target)
            return
        if self.trailing_until is not None and now >= self.trailing_until:
            self.trailing_until = None  # the answer that followed the ok is complete
            return
        if now < self.deadline:
            return
        if not self.on_wire():
            # Every line is acknowledged but the answer has not come: no probe can bring it. The caller sees a
            # response without it (ZStage.position asks again).
            self.gave_up = True
            log.warning("%s was acknowledged, but its answer did not come within %.1f s", self.what(),
                        now - self.start)
            return
        if c.resend_on_timeout:
            self.retransmit(now)
            return
        # once the command's own ok is in, the link is alive and only probe answers are awaited (their oks
        # lost too, with lossy firmware): allow as many probes again before giving up
        if len(self.probe_lines) >= c.options.probes * (2 if self.heard_own_ok else 1):
            raise PrinterTimeout(
                f"no reply to {self.what()} within {now - self.start:.1f} s (expected at most "
                f"{self.deadline_s:.1f} s; {len(self.probe_lines)} M105 probe(s) unanswered); last heard "
                f"{c.io.heard()}")
        # Provoke a reply. A numbered M105 after a lost line makes Marlin ask for what it missed (Resend:);
        # when only the ok was lost it answers "ok T:..." once everything before it is done.
        c.stats.probes += 1
        probe = self.new_line("M105")
        self.probe_lines.append(probe)
        self.probe_answered, self.oks_since_probe = False, 0
        log.warning("no reply to %s within %.1f s; probing with M105 (N%d)", self.what(), now - self.start, probe)
        if self.replay:
            self.replay.append(probe)
        else:
            self.send(probe)
        self.deadline = now + c.options.probe_timeout_s

    def retransmit(self, now: float) -> None:
        """A probe's answer proves nothing to firmware that drops lines unseen: send the line again."""
        if self.retransmits >= self.c.options.probes + 1:
            raise PrinterTimeout(f"no reply to {self.what()} within {now - self.start:.1f} s, sent "
                                 f"{self.retransmits + 1} times; last heard {self.c.io.heard()}")
        self.retransmits += 1
        self.response.retransmitted = True
        log.warning("no reply to %s within %.1f s; sending it again (the firmware drops bad lines silently)",
                    self.what(), now - self.start)
        self.outstanding.clear()
        self.send(self.number)
        self.deadline = now + self.deadline_s * 2 ** self.retransmits  # the firmware may just be slow: back off

    def on_ok(self, reply: Reply, text: str, now: float) -> None:
        c = self.c
        if reply.kind is Kind.ERROR_AS_OK:
            log.warning("firmware: %s (no resend follows; carrying on as if ok)", text)
        if self.resend_to is not None or self.resend_hint is not None:
            # The ok that trails an error report acknowledges nothing: now serve the resend.
            target = self.resend_to if self.resend_to is not None else self.resend_hint
            self.resend_to = self.resend_hint = None
            self.serve_resend(target)
            return
        if not self.outstanding:
            c.stats.stale_oks += 1
            if self.trailing_until is not None:
                # an ok right behind an answer that followed an ok: this one was the line's own (or the probe's)
                # and the first a late one
                self.trailing_until = None
                if self.own_ok_tentative:
                    self.heard_own_ok = True
                log.debug("an ok behind the answer to %s: the ok before it was a stale one", self.what())
            return
        numbered = reply.line is not None
        if numbered and reply.line < self.outstanding[0]:
            c.stats.stale_oks += 1  # ADVANCED_OK and Repetier name the line: a late ok of an older one
            return
        probe = self.latest_probe_out()
        own = False
        if numbered:
            own = self.number in self.outstanding and reply.line == self.number
            self.ack_through(reply.line)
        elif probe is not None and (gcode.parse_temperatures(reply.payload) or self.probe_answered):
            self.ack_through(probe, direct=False)  # M105's answer: all before the probe is done
            c.temperature = reply.payload or c.temperature
        else:
            own = self.outstanding[0] == self.number
            self.ack_through(self.outstanding[0])
            if probe is not None:
                self.oks_since_probe += 1
                self.own_ok_tentative = own
        if self.number not in self.outstanding and self.number not in self.replay and not self.response.ok:
            self.response.ok = text
            if own and reply.payload:
                self.on_data(reply, reply.payload, now)  # the answer on the ok line (ok C: X:... Z:...)
        self.after_ack(now)

    def on_resend(self, reply: Reply, text: str, now: float) -> None:
        c = self.c
        n = reply.line
        self.resend_counts[n] = self.resend_counts.get(n, 0) + 1
        c.stats.resends += 1
        if self.resend_counts[n] > c.options.resend_limit:
            raise ResendLoop(f"the firmware asked for line {n} {self.resend_counts[n]} times; the link is too "
                             f"noisy (check the cable, lower the baud rate); last heard {c.io.heard()}")
        last = self.last()
        if self.number == 0 and (n > last + 1 or n not in c._history):
            # A resend asked for during the M110 handshake counts the firmware's old lines: what it missed is
            # our M110 itself (Marlin takes M110 with any line number).
            n = 0
        if n > last + 1 or (n <= last and n not in c._history):
            raise PrinterError(f"the firmware asked to resend line {n}, but the last line sent was {last}")
        self.resend_to, self.resend_hint = n, None
        self.resend_at = now
        c.state = State.RESEND_PENDING
        self.deadline = max(self.deadline, now + c.options.probe_timeout_s)

    def on_line_error(self, reply: Reply, text: str, now: float) -> None:
        log.warning("firmware: %s", text)
        if reply.line is not None:
            self.resend_hint = 0 if self.number == 0 and reply.line not in self.c._history else reply.line

    def on_busy(self, reply: Reply, text: str, now: float) -> None:
        # A keep-alive: the command is still running. Push the deadline out, but never past a hard limit,
        # except while the firmware waits for its user.
        self.c.stats.busy += 1
        if "paused" in reply.data.lower():
            self.deadline = max(self.deadline, now + self.c.options.keepalive_s)
        else:
            hard = self.start + 4 * self.deadline_s + 300.0
            self.deadline = max(self.deadline, min(now + self.c.options.keepalive_s, hard))

    def on_start(self, reply: Reply, text: str, now: float) -> None:
        raise BoardReset(f"the printer reset (it sent 'start') while waiting for {self.what()}: its position "
                         "and state are lost; the job cannot continue")

    def on_fatal(self, reply: Reply, text: str, now: float) -> None:
        raise PrinterHalted(f"the printer halted: {text!r} (while waiting for {self.what()})")

    def on_error(self, reply: Reply, text: str, now: float) -> None:
        log.warning("firmware error: %s", text)
        self.response.errors.append(text)

    def on_temperature(self, reply: Reply, text: str, now: float) -> None:
        self.c.temperature = text
        probe = self.latest_probe_out()
        if probe is None:
            return  # an auto-report, or the answer of an M105 sent as a command, behind its ok
        if not self.oks_since_probe:
            self.probe_answered = True  # the answer before its ok (Repetier): the next ok is the probe's
            return
        # An ok, then the temperatures: that ok was the probe's, its answer behind it; or it was a late ok of
        # the line and the probe's own follows at once. Either way all before the probe is done.
        if self.own_ok_tentative:
            self.heard_own_ok = False
        self.ack_through(probe, direct=False)
        self.trailing_until = now + self.c.options.data_grace_s
        self.after_ack(now)

    def on_info(self, reply: Reply, text: str, now: float) -> None:
        log.info("firmware: %s", reply.data)

    def on_ignore(self, reply: Reply, text: str, now: float) -> None:
        pass

    def on_data(self, reply: Reply, text: str, now: float) -> None:
        self.response.lines.append(text)  # the command's output
        if not self.seen_expected and self.expect.search(text):
            self.seen_expected = True
            if not self.on_wire() and reply.kind is not Kind.OK:
                self.trailing_until = now + self.c.options.data_grace_s  # the answer came behind its ok
        elif self.trailing_until is not None:
            self.trailing_until = now + self.c.options.data_grace_s  # more of it (M115's Cap: lines)

    HANDLERS = {
        Kind.OK: on_ok, Kind.ERROR_AS_OK: on_ok, Kind.RESEND: on_resend, Kind.LINE_ERROR: on_line_error,
        Kind.BUSY: on_busy, Kind.START: on_start, Kind.FATAL: on_fatal, Kind.ERROR: on_error,
        Kind.TEMPERATURE: on_temperature, Kind.INFO: on_info, Kind.WAIT: on_ignore, Kind.EMPTY: on_ignore,
        Kind.DATA: on_data,
    }
