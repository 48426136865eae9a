"""A G-code client for Marlin-dialect firmware over pyserial: one line in flight, numbered and checksummed.

The client is a small state machine (:class:`State`) over the pure functions of :mod:`drivers.gcode`:

- ``connect``: wait for the boot banner to settle, then the ``M110 N0`` handshake resets the line counter.
- ``command``: send one numbered line and wait for its ``ok`` before a deadline derived from the command's
  expected duration; ``busy:`` keep-alives extend the deadline. On expiry the client sends ``M105`` to provoke a
  reply (a lost ``ok`` is then recovered, a dead link is not) and finally raises :class:`PrinterTimeout`.
- A query's answer is read wherever the firmware puts it: before its ``ok``, on the ``ok`` line, or after it
  (see :class:`_Exchange`). The probe's answer is recognised the same way, by its temperatures, so a lost ``ok``
  is recovered on every dialect.
- ``Resend: n`` is served from a history of sent lines, after the firmware's trailing ``ok`` (or after a short
  grace when an old firmware forgets it); more than ``resend_limit`` requests for one line raise
  :class:`ResendLoop`.
- ``start`` after the handshake means the board reset (:class:`BoardReset`); ``Error:Printer halted``,
  ``fatal:`` and ``!!`` raise :class:`PrinterHalted`; a port error raises :class:`PortError`.
- ``emergency_stop`` writes ``M112`` out of band (firmware with EMERGENCY_PARSER acts on it at once).

The port is anything with pyserial's ``read``/``readline``/``write``/``timeout``; :func:`open_port` makes one from a
URL (a device path, ``spy://...``, ``sim://...``) with :func:`serial.serial_for_url`.
"""

from __future__ import annotations

import enum
import logging
import re
from collections import OrderedDict
from dataclasses import dataclass, field

from drivers import gcode
from drivers.clock import Clock
from drivers.errors import BoardReset, PortError, PrinterError, PrinterHalted, PrinterTimeout, ResendLoop
from drivers.gcode import Kind, Reply

log = logging.getLogger(__name__)


class State(enum.Enum):
    DISCONNECTED = "disconnected"
    CONNECTING = "connecting"
    IDLE = "idle"  # handshake done, nothing in flight
    AWAITING_OK = "awaiting_ok"  # one line in flight
    RESEND_PENDING = "resend_pending"  # a resend was asked for; waiting for the trailing ok before sending it
    PROBING = "probing"  # the deadline passed; an M105 is out to provoke a reply
    AWAITING_DATA = "awaiting_data"  # acknowledged; the answer that follows its ok is still coming
    FAILED = "failed"  # halted, reset, disconnected or unresponsive: only emergency_stop and close are allowed


def _drops_bad_lines(firmware: str) -> bool:
    return "reprapfirmware" in firmware.lower()


def open_port(url: str, baud: int, *, timeout_s: float = 0.1):
    """Open ``url`` with :func:`serial.serial_for_url`, without asserting DTR where the platform allows.

    Raises
    ------
    PortError
        If the port cannot be opened; the message says what to check (permissions, device path).
    """
    import serial  # pyserial; imported here so that the pure parts of drivers need no serial stack

    try:
        port = serial.serial_for_url(url, baudrate=baud, timeout=timeout_s, write_timeout=5.0, do_not_open=True)
        try:
            port.dtr = False  # many boards reset on DTR; resume depends on not resetting (see docs/printing.md)
        except (AttributeError, ValueError, serial.SerialException):
            pass
        port.open()
    except serial.SerialException as exc:
        hint = ""
        text = str(exc)
        if "Permission denied" in text or "Errno 13" in text:
            hint = " (add yourself to the dialout group: sudo usermod -aG dialout $USER, then log in again)"
        elif "No such file" in text or "Errno 2" in text:
            hint = " (is the printer plugged in and powered? ls /dev/ttyACM* /dev/ttyUSB*)"
        raise PortError(f"cannot open serial port {url}: {exc}{hint}") from None
    except ValueError as exc:
        raise PortError(f"cannot open serial port {url}: {exc}") from None
    return port


@dataclass
class Response:
    """What came back for one command: its ``ok`` line and its data (``M114``'s position, ``M115``'s report).

    ``lines`` holds the command's data wherever the firmware put it: the lines before its ``ok``, the payload of
    the ``ok`` line itself (``T:21.3 /0.0``, ``C: X:0.0000 ...``), and the lines after it.
    """

    command: str
    line_number: int
    ok: str = ""
    lines: list[str] = field(default_factory=list)
    elapsed_s: float = 0.0
    sent_s: float = 0.0  # clock time of the line's last transmission: when the firmware (last) received it
    errors: list[str] = field(default_factory=list)  # non-fatal Error: lines the firmware sent meanwhile
    retransmitted: bool = False  # sent again after a timeout (firmware that drops bad lines silently)


@dataclass
class Stats:
    sent: int = 0
    resends: int = 0
    lost_oks_recovered: int = 0
    busy: int = 0
    probes: int = 0
    stale_oks: int = 0


class GcodeClient:
    """A Marlin-dialect G-code client over one serial port.

    Parameters
    ----------
    port
        An open pyserial port (or anything with ``readline``, ``write``, ``timeout``, ``close``).
    clock : Clock
        Read for deadlines and waited on for idle reads; the simulator's virtual clock in dry runs.
    margin_s : float
        Added to every command's expected duration to make its deadline.
    keepalive_s : float
        How far a ``busy:`` keep-alive pushes the deadline out.
    resend_limit : int
        Resend requests of one line tolerated before :class:`ResendLoop`.
    probes : int
        ``M105`` probes sent after a deadline passes before :class:`PrinterTimeout`.
    probe_timeout_s : float
        Deadline of each probe.
    resend_grace_s : float
        How long to wait for the ``ok`` that follows a ``Resend:`` before resending anyway.
    data_grace_s : float
        After an answer that came behind its ``ok``: how long the line must stay quiet before the answer counts
        as complete (``M115``'s ``Cap:`` lines follow its name), and the time an extra ``ok`` is taken as stale.
    transcript : callable(direction: str, text: str, t: float) or None
        Called with ``">"`` for every line written and ``"<"`` for every line read (the run's serial log).
    reopen : callable() -> port, or None
        Opens the port again; :meth:`rescue` uses it to reach the firmware after the link failed.
    """

    def __init__(self, port, clock: Clock, *, margin_s: float = 5.0, keepalive_s: float = 10.0,
                 resend_limit: int = 10, probes: int = 2, probe_timeout_s: float = 5.0,
                 resend_grace_s: float = 1.0, history: int = 64, transcript=None, reopen=None,
                 data_grace_s: float = 0.25):
        self.port = port
        self.clock = clock
        self.margin_s = margin_s
        self.keepalive_s = keepalive_s
        self.resend_limit = resend_limit
        self.probes = probes
        self.probe_timeout_s = probe_timeout_s
        self.resend_grace_s = resend_grace_s
        self.data_grace_s = data_grace_s
        self.transcript = transcript
        self.reopen = reopen
        # RepRapFirmware drops a line with a bad checksum without a word: no error, no resend. Against such
        # firmware a timed-out line is sent again (every command this package sends is idempotent) before the
        # M105 probe, whose answer proves nothing there. Set from the banner or M115 by connect().
        self.resend_on_timeout = False
        self.banner: list[str] = []
        self.state = State.DISCONNECTED
        self.booted = False  # the board printed 'start' while connecting
        self.stats = Stats()
        self.capabilities: dict[str, str] = {}
        self.temperature: str = ""
        self._history: OrderedDict[int, str] = OrderedDict()
        self._history_size = history
        self._next = 0
        self._partial = b""
        self._last_heard = ("", None)
        self._failure: PrinterError | None = None

    # ---------------------------------------------------------------- wire
    def _write(self, text: str) -> None:
        try:
            self.port.write(text.encode("ascii") + b"\n")
            flush = getattr(self.port, "flush", None)
            if flush:
                flush()
        except Exception as exc:  # noqa: BLE001 - SerialException, OSError, write timeouts
            raise self._fail(PortError(f"serial write failed ({exc}) while sending {text!r}")) from None
        if self.transcript:
            self.transcript(">", text, self.clock.monotonic())
        log.debug("> %s", text)

    def _read_line(self) -> str | None:
        """One line, or None when the port's timeout passed first (pyserial's silent ``b''``)."""
        before = self.clock.monotonic()
        timeout = getattr(self.port, "timeout", None) or 0.05
        try:
            chunk = self.port.readline()
        except Exception as exc:  # noqa: BLE001 - SerialException, OSError when the cable goes
            raise self._fail(PortError(f"serial read failed ({exc}); last heard {self._heard()}")) from None
        if chunk:
            self._partial += chunk
        if not self._partial.endswith(b"\n"):
            if not chunk:
                # The read timed out. A virtual clock need not move while we block on a port, so wait the
                # port's timeout on the clock when it did not pass: deadlines then hold on either clock.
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

    def _heard(self) -> str:
        text, t = self._last_heard
        if t is None:
            return "nothing yet"
        return f"{text!r} {self.clock.monotonic() - t:.1f} s ago"

    def _fail(self, error: PrinterError) -> PrinterError:
        self.state = State.FAILED
        self._failure = error
        return error

    def _remember(self, number: int, command: str) -> str:
        line = gcode.format_line(number, command)
        self._history[number] = command
        while len(self._history) > self._history_size:
            self._history.popitem(last=False)
        return line

    def _transmit(self, number: int) -> None:
        if number not in self._history:
            raise self._fail(PrinterError(f"firmware asked for line {number}, which is no longer in the history"))
        self._write(gcode.format_line(number, self._history[number]))
        self.stats.sent += 1

    # ---------------------------------------------------------------- connection
    def connect(self, *, boot_wait_s: float = 2.0, settle_s: float = 0.5, max_wait_s: float = 10.0,
                query_capabilities: bool = True) -> dict[str, str]:
        """Wait for the boot banner to end, reset the line counter with ``M110 N0`` and read ``M115``.

        Opening the port resets many boards: the banner (``start``, ``echo:...``) is read and dropped until the
        line goes quiet for ``settle_s`` (at most ``max_wait_s``); with no banner at all, ``boot_wait_s`` of
        silence is enough. An idle board's ``wait`` lines count as silence.

        Returns
        -------
        dict
            The firmware's ``M115`` capabilities (may be empty).

        Raises
        ------
        PrinterError
            If the firmware does not answer the handshake.
        """
        self.state = State.CONNECTING
        self.booted = False
        start = self.clock.monotonic()
        quiet_since = start
        while True:
            text = self._read_line()
            now = self.clock.monotonic()
            if text is not None:
                reply = gcode.parse_reply(text)
                if reply.kind is Kind.WAIT:
                    continue  # an idle board's keep-alive (Repetier, Smoothieware): silence, not banner
                self.banner.append(text)
                if reply.kind is Kind.START:
                    self.booted = True
                elif reply.kind is Kind.FATAL:
                    raise self._fail(PrinterHalted(f"the printer is halted: {text!r} (reset it, or send M999)"))
                quiet_since = now
                continue
            quiet = now - quiet_since
            if (self.booted and quiet >= settle_s) or quiet >= boot_wait_s or now - start >= max_wait_s:
                break
        self._history.clear()
        self._next = 0
        self.state = State.IDLE
        self.resend_on_timeout = _drops_bad_lines(" ".join(self.banner))
        self.command("M110 N0", timeout_s=self.probe_timeout_s)
        if query_capabilities:
            for _ in range(2):  # once more if the answer was lost (the probe's ok carries no capabilities)
                response = self.command("M115", timeout_s=self.probe_timeout_s, expect=r"FIRMWARE_NAME")
                self.capabilities = gcode.parse_capabilities(response.lines + [response.ok])
                if self.capabilities:
                    break
            name = self.capabilities.get("FIRMWARE_NAME", "")
            self.resend_on_timeout = self.resend_on_timeout or _drops_bad_lines(name)
            if self.resend_on_timeout:
                log.info("firmware %r drops bad lines silently: timed-out lines will be sent again", name)
        return self.capabilities

    def close(self) -> None:
        try:
            self.port.close()
        except Exception:  # noqa: BLE001 - closing a dead port must not hide the first error
            pass
        if self.state is not State.FAILED:
            self.state = State.DISCONNECTED

    def emergency_stop(self) -> None:
        """Write ``M112`` out of band: firmware with EMERGENCY_PARSER stops at once, without waiting its turn.

        Never raises: this is the last resort of a failing run.
        """
        try:
            self.port.write(b"M112\n")
            if self.transcript:
                self.transcript(">", "M112", self.clock.monotonic())
        except Exception as exc:  # noqa: BLE001
            log.error("could not send M112: %s", exc)
        self.state = State.FAILED

    def rescue(self, commands: list[str], *, timeout_s: float = 3.0) -> str:
        """After the link failed (a disconnect): open the port again and send ``commands`` unnumbered.

        For the safe stop only (the light off, an emergency stop): Marlin accepts a line without number and
        checksum. A board that resets on the reopen (DTR) comes up with the light off, which is as good. When
        the commands go unacknowledged, ``M112`` follows (the emergency parser acts even on a hung firmware).

        The oks are no proof: a line that was out when the link failed may be answered after the reopen (a busy
        board answers the exposure's light-on late), and its ok would pass for the light-off's. So ``M115``
        follows the commands as a fence, as in :meth:`_resync`: the board runs lines in order, and its
        ``FIRMWARE_NAME`` line, which no line of a run asks for, comes only after ``commands`` have run.

        Returns
        -------
        str
            ``"acknowledged"``, ``"rebooted"``, ``"emergency_stop"`` (M112 sent on the new port), or
            ``"unreachable"``. Never raises.
        """
        if self.reopen is None:
            return "unreachable"
        try:
            try:
                self.port.close()
            except Exception:  # noqa: BLE001
                pass
            self.port = self.reopen()
            self._partial = b""
            for command in commands + ["M115"]:
                self._raw(command)
            deadline = self.clock.monotonic() + timeout_s
            while self.clock.monotonic() < deadline:
                text = self._read_line()
                if text is None:
                    continue
                kind = gcode.parse_reply(text).kind
                if kind is Kind.START:
                    return "rebooted"
                if kind is Kind.FATAL:
                    return "emergency_stop" if "M112" in commands else "acknowledged"
                if "FIRMWARE_NAME" in text:
                    return "acknowledged"
            self._raw("M112")
            return "emergency_stop"
        except Exception as exc:  # noqa: BLE001 - the link is gone for good
            log.error("could not reach the printer again: %s", exc)
            return "unreachable"

    def _raw(self, command: str) -> None:
        self.port.write(command.encode("ascii") + b"\n")
        flush = getattr(self.port, "flush", None)
        if flush:
            flush()
        if self.transcript:
            self.transcript(">", command, self.clock.monotonic())

    @property
    def usable(self) -> bool:
        return self.state is State.IDLE

    def settle(self, timeout_s: float = 5.0) -> bool:
        """After an interruption mid-command (Ctrl-C): wait for the outstanding ``ok`` and return to IDLE.

        Returns True when the link is idle again; False when it is not (nothing came, a resend was asked for,
        the board reset or halted): then only :meth:`emergency_stop` can be trusted to reach the firmware.
        Never raises.
        """
        if self.state is State.IDLE:
            return True
        if self.state in (State.FAILED, State.DISCONNECTED, State.CONNECTING):
            return False
        if self.state is State.AWAITING_DATA:
            self.state = State.IDLE  # the line was acknowledged; only its answer was still coming
            return True
        deadline = self.clock.monotonic() + timeout_s
        try:
            while self.clock.monotonic() < deadline:
                text = self._read_line()
                if text is None:
                    continue
                kind = gcode.parse_reply(text).kind
                if kind in (Kind.OK, Kind.ERROR_AS_OK):
                    self.state = State.IDLE
                    return True
                if kind in (Kind.RESEND, Kind.START, Kind.FATAL):
                    break
        except BaseException as exc:  # noqa: BLE001 - settling is part of a safe stop
            log.error("could not settle the link: %s", exc)
        self._fail(PrinterError("the link did not settle after an interruption"))
        return False

    # ---------------------------------------------------------------- commands
    def command(self, command: str, *, duration_s: float = 0.0, timeout_s: float | None = None,
                expect: str | None = None, strict: bool = True) -> Response:
        """Send one command and wait for its acknowledgement.

        Parameters
        ----------
        command : str
            One G-code command (no line number, no checksum).
        duration_s : float
            How long the command is expected to take (a move's distance / feed, a dwell): the deadline is
            ``duration_s + margin_s`` unless ``timeout_s`` is given.
        timeout_s : float or None
            An explicit deadline, instead of ``duration_s + margin_s``.
        expect : str or None
            A regular expression the command's answer matches (``M114``'s ``Z:``): the command is done once both
            its ``ok`` and a line (or ``ok`` payload) matching it came, in either order. When the answer comes
            after an ``ok``, a second ``ok`` right behind it is the command's own and the first a stale one.
        strict : bool
            Raise :class:`PrinterError` when the firmware reported an ``Error:`` while the command was in
            flight (a refused light or move must not pass for done).

        Returns
        -------
        Response

        Raises
        ------
        PrinterTimeout, BoardReset, PrinterHalted, ResendLoop, PortError
        """
        if self.state is State.FAILED:
            raise PrinterError(f"the printer link failed earlier ({self._failure}); not sending {command!r}")
        if self.state is not State.IDLE:
            raise PrinterError(f"cannot send {command!r} in state {self.state.value} (one line in flight)")
        command = gcode.strip_comment(command)
        number = self._next
        self._next += 1
        if command.split()[0].upper() == "M110":
            number = 0  # M110 N0 is sent as line 0 and sets the next line to 1
            self._next = 1
        self._remember(number, command)
        deadline_s = timeout_s if timeout_s is not None else duration_s + self.margin_s
        response = Response(command, number)
        t0 = self.clock.monotonic()
        self._transmit(number)
        response.sent_s = self.clock.monotonic()
        self.state = State.AWAITING_OK
        try:
            self._await(number, response, deadline_s, re.compile(expect) if expect else None)
        except PrinterError as exc:
            if self.state is not State.FAILED:
                self._fail(exc)
            raise
        self.state = State.IDLE
        if response.retransmitted:
            self._resync(command, deadline_s)
        response.elapsed_s = self.clock.monotonic() - t0
        if response.errors and strict:
            raise self._fail(PrinterError(f"the firmware answered {command!r} with {response.errors[0]!r}"))
        return response

    def _resync(self, command: str, timeout_s: float) -> None:
        """After a line was sent twice, both copies may run and answer: one ``ok`` too many is on its way.

        A query whose answer no stale reply can carry (``M115``'s ``FIRMWARE_NAME``, or ``M114``'s position
        after a duplicated ``M115``) lets the expect rule of :meth:`_await` skip the extra ``ok``.
        """
        if command.split()[0].upper() == "M115":
            self.command("M114", expect=r"\bZ:", timeout_s=timeout_s + self.margin_s)
        else:
            self.command("M115", expect=r"FIRMWARE_NAME", timeout_s=timeout_s + self.margin_s)

    def _await(self, number: int, response: Response, deadline_s: float, expect) -> None:
        """Run the exchange of one command until every line sent for it is acknowledged (see :class:`_Exchange`)."""
        _Exchange(self, number, response, deadline_s, expect).run()


class _Exchange:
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

    def serve_resend(self, r: int) -> None:
        if r < self.number - 1:
            # Lines before the previous one were acknowledged and ran: asking for them again means the firmware
            # lost its line count, as a board that reset without saying 'start' does. Replaying them would run
            # them twice.
            raise BoardReset(f"the firmware asked for line {r} again while waiting for {self.what()}: it lost "
                             "its line count (a reset without 'start'?); its position and state are lost; the job "
                             "cannot continue")
        last = self.last()
        self.ack_through(r - 1, direct=False)  # the firmware has everything before r
        self.outstanding.clear()
        self.replay[:] = list(range(r, last + 1))
        if self.replay:
            self.send(self.replay.pop(0))

    # ------------------------------------------------------------ the loop
    def run(self) -> None:
        while not self.finished():
            text = self.c._read_line()
            now = self.clock.monotonic()
            if text is None:
                self.on_silence(now)
                continue
            reply = gcode.parse_reply(text)
            handler = self.HANDLERS.get(reply.kind, _Exchange.on_data)
            handler(self, reply, text, now)
        if not self.heard_own_ok and self.probe_lines:
            self.c.stats.lost_oks_recovered += 1
            log.warning("recovered a lost ok of %s with M105", self.what())

    def on_silence(self, now: float) -> None:
        c = self.c
        if self.resend_to is not None and now - self.resend_at >= c.resend_grace_s:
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
        if len(self.probe_lines) >= c.probes * (2 if self.heard_own_ok else 1):
            raise PrinterTimeout(
                f"no reply to {self.what()} within {now - self.start:.1f} s (expected at most "
                f"{self.deadline_s:.1f} s; {len(self.probe_lines)} M105 probe(s) unanswered); last heard "
                f"{c._heard()}")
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
        self.deadline = now + c.probe_timeout_s

    def retransmit(self, now: float) -> None:
        """A probe's answer proves nothing to firmware that drops lines unseen: send the line again."""
        if self.retransmits >= self.c.probes + 1:
            raise PrinterTimeout(f"no reply to {self.what()} within {now - self.start:.1f} s, sent "
                                 f"{self.retransmits + 1} times; last heard {self.c._heard()}")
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
        if self.resend_counts[n] > c.resend_limit:
            raise ResendLoop(f"the firmware asked for line {n} {self.resend_counts[n]} times; the link is too "
                             f"noisy (check the cable, lower the baud rate); last heard {c._heard()}")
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
        self.deadline = max(self.deadline, now + c.probe_timeout_s)

    def on_line_error(self, reply: Reply, text: str, now: float) -> None:
        log.warning("firmware: %s", text)
        if reply.line is not None:
            self.resend_hint = 0 if self.number == 0 and reply.line not in self.c._history else reply.line

    def on_busy(self, reply: Reply, text: str, now: float) -> None:
        # A keep-alive: the command is still running. Push the deadline out, but never past a hard limit,
        # except while the firmware waits for its user.
        self.c.stats.busy += 1
        if "paused" in reply.data.lower():
            self.deadline = max(self.deadline, now + self.c.keepalive_s)
        else:
            hard = self.start + 4 * self.deadline_s + 300.0
            self.deadline = max(self.deadline, min(now + self.c.keepalive_s, hard))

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
        self.trailing_until = now + self.c.data_grace_s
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
                self.trailing_until = now + self.c.data_grace_s  # the answer came behind its ok
        elif self.trailing_until is not None:
            self.trailing_until = now + self.c.data_grace_s  # more of it (M115's Cap: lines)

    HANDLERS = {
        Kind.OK: on_ok, Kind.ERROR_AS_OK: on_ok, Kind.RESEND: on_resend, Kind.LINE_ERROR: on_line_error,
        Kind.BUSY: on_busy, Kind.START: on_start, Kind.FATAL: on_fatal, Kind.ERROR: on_error,
        Kind.TEMPERATURE: on_temperature, Kind.INFO: on_info, Kind.WAIT: on_ignore, Kind.EMPTY: on_ignore,
        Kind.DATA: on_data,
    }
