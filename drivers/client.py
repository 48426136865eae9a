"""A G-code client for Marlin-dialect firmware over pyserial: one line in flight, numbered and checksummed.

The client is a small state machine (:class:`State`) over the pure functions of :mod:`drivers.gcode`:

- ``connect``: the light-off first of all (unnumbered), then wait for the boot banner to settle, then the
  ``M110 N0`` handshake resets the line counter and ``M115`` fences off stale oks.
- ``command``: send one numbered line and wait for its ``ok`` before a deadline derived from the command's
  expected duration; ``busy:`` keep-alives extend the deadline. On expiry the client sends ``M105`` to provoke a
  reply (a lost ``ok`` is then recovered, a dead link is not) and finally raises :class:`PrinterTimeout`.
- A query's answer is read wherever the firmware puts it: before its ``ok``, on the ``ok`` line, or after it
  (see :class:`drivers.exchange.Exchange`). The probe's answer is recognised the same way, by its temperatures,
  so a lost ``ok`` is recovered on every dialect.
- ``Resend: n`` is served from a history of sent lines, after the firmware's trailing ``ok`` (or after a short
  grace when an old firmware forgets it); more than ``resend_limit`` requests for one line raise
  :class:`ResendLoop`.
- ``start`` after the handshake means the board reset (:class:`BoardReset`); ``Error:Printer halted``,
  ``fatal:`` and ``!!`` raise :class:`PrinterHalted`; a port error raises :class:`PortError`.
- ``emergency_stop`` writes ``M112`` out of band (firmware with EMERGENCY_PARSER acts on it at once).
- ``sequence`` writes several lines as one burst (an exposure's light-on, dwell and light-off, which the board
  then finishes on its own) and returns a :class:`Sequence` whose lines are acknowledged in order.

The port is anything with pyserial's ``read``/``readline``/``write``/``timeout``; :func:`drivers.port.open_port`
makes one from a URL (a device path, ``spy://...``, ``sim://...``) with :func:`serial.serial_for_url`, exclusively
on POSIX. The exchange of one command, a handler for each kind of reply, is :class:`drivers.exchange.Exchange`;
a burst's is :class:`drivers.sequence.Sequence`.
"""

from __future__ import annotations

import logging
import re
from collections import OrderedDict

from drivers import gcode
from drivers.clock import Clock
from drivers.errors import PortError, PrinterError, PrinterHalted
from drivers.exchange import Exchange
from drivers.gcode import Kind
from drivers.link import Response, State, Stats
from drivers.options import ClientOptions, ConnectOptions
from drivers.sequence import Sequence
from drivers.wire import LineIO

log = logging.getLogger(__name__)


def _drops_bad_lines(firmware: str) -> bool:
    return "reprapfirmware" in firmware.lower()


class GcodeClient:
    """A Marlin-dialect G-code client over one serial port.

    Parameters
    ----------
    port
        An open pyserial port (or anything with ``readline``, ``write``, ``timeout``, ``close``).
    clock : Clock
        Read for deadlines and waited on for idle reads; the simulator's virtual clock in dry runs.
    options : ClientOptions
        The client's timing: deadlines, probes, resends, the history kept for resends.
    transcript : callable(direction: str, text: str, t: float) or None
        Called with ``">"`` for every line written and ``"<"`` for every line read (the run's serial log).
    reopen : callable() -> port, or None
        Opens the port again; the safe stop uses it to reach the firmware after the link failed
        (:func:`drivers.safe_stop.rescue`).
    """

    def __init__(self, port, clock: Clock, options: ClientOptions = ClientOptions(), *, transcript=None,
                 reopen=None):
        self.io = LineIO(port, clock, transcript)
        self.clock = clock
        self.options = options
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
        self._next = 0
        self._failure: PrinterError | None = None

    # ---------------------------------------------------------------- wire
    def _write(self, lines: list[str], what: str) -> None:
        try:
            self.io.write(lines, what=what)
        except PortError as exc:
            raise self._fail(exc) from None

    def _read_line(self) -> str | None:
        """One line, or None when the port's timeout passed first (pyserial's silent ``b''``)."""
        try:
            return self.io.read_line()
        except PortError as exc:
            raise self._fail(exc) from None

    def _check_idle(self, what, busy: str) -> None:
        if self.state is State.FAILED:
            raise PrinterError(f"the printer link failed earlier ({self._failure}); not sending {what!r}")
        if self.state is not State.IDLE:
            raise PrinterError(f"cannot send {what!r} in state {self.state.value} ({busy})")

    def _fail(self, error: PrinterError) -> PrinterError:
        self.state = State.FAILED
        self._failure = error
        return error

    def _remember(self, number: int, command: str) -> str:
        line = gcode.format_line(number, command)
        self._history[number] = command
        while len(self._history) > self.options.history:
            self._history.popitem(last=False)
        return line

    def _transmit(self, number: int) -> None:
        if number not in self._history:
            raise self._fail(PrinterError(f"firmware asked for line {number}, which is no longer in the history"))
        line = gcode.format_line(number, self._history[number])
        self._write([line], f"sending {line!r}")
        self.stats.sent += 1

    # ---------------------------------------------------------------- connection
    def connect(self, options: ConnectOptions = ConnectOptions(), *, light_off: str | None = None) -> dict[str, str]:
        """Switch the light off, wait for the boot banner to end, reset the line counter with ``M110 N0`` and read
        ``M115``.

        ``light_off`` (the profile's off command) is written unnumbered the moment the port is open, before
        anything is read or sent: a board left with the light on by a host that died gets it switched off
        first. (A board that resets on the open loses it, and comes up dark anyway.) Opening the port resets
        many boards: the banner (``start``, ``echo:...``) is read and dropped until the line goes quiet for
        ``options.settle_s`` (at most ``max_wait_s``); with no banner at all, ``boot_wait_s`` of silence is enough. An
        idle board's ``wait`` lines count as silence. ``M115`` waits for its ``FIRMWARE_NAME`` line, so that the
        oks of lines a dead host left in the board (and of the light-off) are skipped as stale, not taken for
        the answers of this host's lines.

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
        if light_off:
            self._write([gcode.strip_comment(light_off)], "switching the light off")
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
            if (self.booted and quiet >= options.settle_s) or quiet >= options.boot_wait_s or \
                    now - start >= options.max_wait_s:
                break
        self._history.clear()
        self._next = 0
        self.state = State.IDLE
        self.resend_on_timeout = _drops_bad_lines(" ".join(self.banner))
        self.command("M110 N0", timeout_s=self.options.probe_timeout_s)
        if options.query_capabilities:
            for _ in range(2):  # once more if the answer was lost (the probe's ok carries no capabilities)
                response = self.command("M115", timeout_s=self.options.probe_timeout_s, expect=r"FIRMWARE_NAME")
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
            self.io.port.close()
        except Exception:  # noqa: BLE001 - closing a dead port must not hide the first error
            pass
        if self.state is not State.FAILED:
            self.state = State.DISCONNECTED

    def emergency_stop(self) -> None:
        """Write ``M112`` out of band: firmware with EMERGENCY_PARSER stops at once, without waiting its turn.

        Never raises: this is the last resort of a failing run.
        """
        try:
            self.io.write(["M112"], what="sending M112", flush=False)
        except Exception as exc:  # noqa: BLE001 - a failing port, or a serial log that cannot be written
            log.error("could not send M112: %s", exc)
        self.state = State.FAILED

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
        self._check_idle(command, "one line in flight")
        command = gcode.strip_comment(command)
        number = self._next
        self._next += 1
        if command.split()[0].upper() == "M110":
            number = 0  # M110 N0 is sent as line 0 and sets the next line to 1
            self._next = 1
        self._remember(number, command)
        deadline_s = timeout_s if timeout_s is not None else duration_s + self.options.margin_s
        response = Response(command, number)
        t0 = self.clock.monotonic()
        self._transmit(number)
        response.sent_s = self.clock.monotonic()
        self.state = State.AWAITING_OK
        try:
            Exchange(self, number, response, deadline_s, re.compile(expect) if expect else None).run()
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

    def sequence(self, commands: list[str], *, duration_s: float) -> "Sequence":
        """Write ``commands`` as one burst of numbered lines, and return the exchange that acknowledges them.

        For a sequence the board must finish on its own once it has it, whatever the host does next: the
        exposure's light-on, dwell (``G4``) and light-off, so that a host that dies after the burst cannot
        leave the light on. Every line is written at once, before any reply is read; after a ``Resend: n`` the
        lines from ``n`` on go out at once again. Only for firmware that reports each refused line (Marlin's
        line protocol): one that drops a line without a word (:attr:`resend_on_timeout`) could lose the dwell
        and run the light-off at once, unseen.

        Parameters
        ----------
        commands : list of str
            G-code commands, in the order the board runs them.
        duration_s : float
            How long the board takes to run them all (the dwell): the last ``ok`` is due by this plus
            ``margin_s`` after the burst, and ``busy:`` keep-alives extend that, as for :meth:`command`.

        Returns
        -------
        Sequence
            Call :meth:`Sequence.wait` until it returns True: the client has a burst in flight until then.

        Raises
        ------
        PrinterError
            If the link failed earlier, a line is in flight, or the firmware drops lines silently.
        PortError
            If the burst cannot be written.
        """
        self._check_idle(commands, "one exchange at a time")
        if self.resend_on_timeout:
            raise PrinterError("this firmware drops refused lines without a word: a buffered sequence could lose "
                               "a line unseen")
        numbers, lines = [], []
        for command in commands:
            numbers.append(self._next)
            lines.append(self._remember(self._next, gcode.strip_comment(command)))
            self._next += 1
        seq = Sequence(self, numbers, Response(" | ".join(commands), numbers[-1]), duration_s + self.options.margin_s)
        self._write(lines, f"sending {commands!r}")
        self.stats.sent += len(lines)
        seq.response.sent_s = self.clock.monotonic()
        self.state = State.AWAITING_OK
        return seq

    def _resync(self, command: str, timeout_s: float) -> None:
        """After a line was sent twice, both copies may run and answer: one ``ok`` too many is on its way.

        A query whose answer no stale reply can carry (``M115``'s ``FIRMWARE_NAME``, or ``M114``'s position
        after a duplicated ``M115``) lets the expect rule of :class:`drivers.exchange.Exchange` skip the extra ``ok``.
        """
        if command.split()[0].upper() == "M115":
            self.command("M114", expect=r"\bZ:", timeout_s=timeout_s + self.options.margin_s)
        else:
            self.command("M115", expect=r"FIRMWARE_NAME", timeout_s=timeout_s + self.options.margin_s)
