"""Pure G-code line formatting and reply parsing for the Marlin dialect (and the variants hosts meet in the wild).

Nothing here does I/O: :mod:`drivers.client` runs its state machine over these functions, and the tests check
them against tables of lines taken from real firmware logs (see docs/printer-notes.md).

A query's answer (its *payload*: ``M105``'s temperatures, ``M114``'s position, ``M115``'s name) may come on lines
of its own before the ``ok`` (Marlin), on the ``ok`` line itself (``ok T:21.3 /0.0``, Smoothieware's
``ok C: X:0.0000 ...``), or after the ``ok`` (Repetier answers ``M115`` that way). The parsers here read a
payload wherever it stands: :attr:`Reply.payload` is what an ``ok`` line carries besides its flow-control fields,
and :func:`parse_position`, :func:`parse_temperatures` and :func:`parse_capabilities` read a data line and an
``ok`` line alike.
"""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass


def checksum(text: str) -> int:
    """XOR of every byte of ``text`` (the part of a line before ``*``), as Marlin computes it.

    >>> checksum("N1 M105")
    38
    """
    value = 0
    for byte in text.encode("ascii"):
        value ^= byte
    return value


def strip_comment(command: str) -> str:
    """``command`` without a ``;`` comment and surrounding white space."""
    return command.split(";", 1)[0].strip()


def format_line(number: int, command: str) -> str:
    """The numbered, checksummed line ``N<n> <command>*<checksum>`` (without the newline).

    Parameters
    ----------
    number : int
        The line number, >= 0.
    command : str
        One G-code command; a ``;`` comment is dropped.

    Raises
    ------
    ValueError
        If the command is empty or holds ``*`` or a line break (they would corrupt the checksum framing).

    >>> format_line(0, "M110 N0")
    'N0 M110 N0*125'
    """
    command = strip_comment(command)
    if not command:
        raise ValueError("empty G-code command")
    if any(c in command for c in "*\r\n"):
        raise ValueError(f"G-code command must not contain '*' or a line break: {command!r}")
    if number < 0:
        raise ValueError(f"line number must be >= 0, got {number}")
    body = f"N{number} {command}"
    return f"{body}*{checksum(body)}"


class Kind(enum.Enum):
    """What a line from the firmware means to the host."""

    OK = "ok"  # acknowledgement; may carry a line number and data
    RESEND = "resend"  # the firmware asks for line `line` again
    LINE_ERROR = "line_error"  # a transmission error; a resend of `line` usually follows
    ERROR_AS_OK = "error_as_ok"  # an error after which no resend follows: go on as if ok came
    ERROR = "error"  # another, non-fatal error report
    BUSY = "busy"  # keep-alive while a long command runs
    WAIT = "wait"  # keep-alive while idle
    INFO = "info"  # echo: and // lines: information, never an acknowledgement
    TEMPERATURE = "temperature"  # an auto-reported temperature line (no ok)
    START = "start"  # the board (re)booted
    FATAL = "fatal"  # the firmware halted
    DATA = "data"  # any other line: a command's output (M114 position, M115 capabilities)
    EMPTY = "empty"


@dataclass(frozen=True)
class Reply:
    """One parsed line from the firmware.

    Attributes
    ----------
    kind : Kind
    text : str
        The line as received, stripped of white space at both ends.
    line : int or None
        For OK, the acknowledged line number when the firmware sends one (ADVANCED_OK ``ok N12``, Repetier
        ``ok 12``); for RESEND and LINE_ERROR, the line the firmware wants next.
    data : str
        What follows ``ok`` (``T:21.2 /0.0 ...``), or the message of an error, busy or info line.
    payload : str
        For OK, the data the ``ok`` line carries besides its flow-control fields (ADVANCED_OK's ``N12 P15 B3``,
        Repetier's line number): ``T:21.3 /0.0 B:21.3 /0.0``, ``C: X:0.0000 Y:0.0000 Z:1.2500``; else ``""``.
    """

    kind: Kind
    text: str
    line: int | None = None
    data: str = ""
    payload: str = ""


_OK = re.compile(r"^ok(?:\s+(?P<rest>.*))?$")
_OK_N = re.compile(r"^N(?P<n>\d+)\b")
_OK_REPETIER = re.compile(r"^(?P<n>\d+)$")
# ADVANCED_OK's fields: N<line>, P<planner slots free>, B<buffer slots free> (no colon, unlike B:<bed temp>)
_OK_FLOW = re.compile(r"^(?:[NPB]\d+(?:\s+|$))+")
_RESEND = re.compile(r"^(?:resend|rs)\s*:?\s*N?\s*(?P<n>\d+)", re.IGNORECASE)
_LAST_LINE = re.compile(r"last\s*line\s*:?\s*(?P<n>\d+)", re.IGNORECASE)
_EXPECTED = re.compile(r"expected\s+line\s+(?P<n>\d+)", re.IGNORECASE)
_TEMPERATURE = re.compile(r"^(?:T\d*|B|C|P|A|R):\s*-?\d")
# Marlin's kill() and stop() texts, and RepRapFirmware's ("printer is halted", "... Use M999 to restart"):
# a firmware that wants M999 has stopped.
_FATAL_TEXTS = ("printer halted", "kill() called", "printer stopped", "printer is halted", "use m999")


def parse_reply(raw: str | bytes) -> Reply:
    """Classify one line received from the firmware.

    >>> parse_reply("Resend: 5")
    Reply(kind=<Kind.RESEND: 'resend'>, text='Resend: 5', line=5, data='')
    """
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    text = raw.strip()
    if not text:
        return Reply(Kind.EMPTY, text)
    lower = text.lower()

    m = _OK.match(text)
    if m:
        rest = (m.group("rest") or "").strip()
        number = None
        n = _OK_N.match(rest) or _OK_REPETIER.match(rest)
        if n:
            number = int(n.group("n"))
        payload = "" if _OK_REPETIER.match(rest) else _OK_FLOW.sub("", rest, count=1).strip()
        return Reply(Kind.OK, text, number, rest, payload)

    m = _RESEND.match(text)
    if m:
        return Reply(Kind.RESEND, text, int(m.group("n")), text)

    if text.startswith("!!") or lower.startswith("fatal"):
        return Reply(Kind.FATAL, text, None, text.lstrip("!").split(":", 1)[-1].strip())
    if any(t in lower for t in _FATAL_TEXTS):
        return Reply(Kind.FATAL, text, None, text)

    if lower.startswith("error"):
        message = text.split(":", 1)[1].strip() if ":" in text else text[5:].strip()
        mlow = message.lower()
        if mlow.startswith("no line number with checksum"):
            # Marlin drops the line and sends neither resend nor ok: the host must carry on as if ok came.
            return Reply(Kind.ERROR_AS_OK, text, None, message)
        m = _EXPECTED.search(message)
        if m:
            return Reply(Kind.LINE_ERROR, text, int(m.group("n")), message)
        if "checksum" in mlow or "line number" in mlow:
            m = _LAST_LINE.search(message)
            return Reply(Kind.LINE_ERROR, text, int(m.group("n")) + 1 if m else None, message)
        return Reply(Kind.ERROR, text, None, message)

    body = text[5:].strip() if lower.startswith("echo:") else text
    blow = body.lower()
    if blow.startswith("busy:"):
        return Reply(Kind.BUSY, text, None, body[5:].strip())
    if lower == "wait":
        return Reply(Kind.WAIT, text)
    if lower == "start":
        return Reply(Kind.START, text)
    if lower.startswith("echo:") or text.startswith("//"):
        return Reply(Kind.INFO, text, None, body.lstrip("/").strip())
    if _TEMPERATURE.match(text):
        return Reply(Kind.TEMPERATURE, text, None, text)
    return Reply(Kind.DATA, text, None, text)


_AXIS = re.compile(r"(?<![A-Za-z])(?P<axis>[XYZE]):\s*(?P<value>-?\d+(?:\.(?P<frac>\d*))?)")


@dataclass(frozen=True)
class Position:
    """A position reported by ``M114``, in millimetres, and how many decimals the firmware printed for Z."""

    x_mm: float | None
    y_mm: float | None
    z_mm: float
    z_decimals: int

    @property
    def z_um(self) -> int:
        return round(self.z_mm * 1000.0)

    @property
    def resolution_um(self) -> float:
        """Half the last printed digit of Z, in micrometres: the rounding the report itself may carry."""
        return 0.5 * 10.0 ** (3 - self.z_decimals)


def parse_position(text: str) -> Position | None:
    """The planned position in an ``M114`` report, or None when ``text`` is not one.

    Only the part before ``Count`` is read: the counts after it are stepper steps, not millimetres.

    >>> parse_position("X:0.00 Y:0.00 Z:1.25 E:0.00 Count X:0 Y:0 Z:500").z_um
    1250
    """
    head = re.split(r"\bCount\b", text, maxsplit=1)[0]
    found = {m.group("axis"): m for m in _AXIS.finditer(head)}
    if "Z" not in found:
        return None
    z = found["Z"]

    def value(axis):
        return float(found[axis].group("value")) if axis in found else None

    return Position(value("X"), value("Y"), float(z.group("value")), len(z.group("frac") or ""))


_SENSOR = re.compile(r"(?<![A-Za-z@])(?P<sensor>T\d*|B|C|P|A|R):\s*(?P<now>-?\d+(?:\.\d*)?)(?:\s*/\s*-?\d+(?:\.\d*)?)?")
_HEATER = re.compile(r"(?<![A-Za-z@])(?:T\d*|B):\s*-?\d+(?:\.\d*)?\s*/\s*-?\d+(?:\.\d*)?")


def parse_temperatures(text: str) -> dict[str, float]:
    """The current temperatures in an ``M105`` answer or an auto-report, by sensor (``T``, ``T0``, ``B``...), in degC.

    ``text`` may be an ``ok`` line (``ok T:21.3 /0.0 B:21.3 /0.0``), a line of its own (Repetier's
    ``T:21.2 /0.0 B:22.9 /0.0``, Klipper's ``B:22.9 /0.0 T0:21.2 /0.0``), with Marlin's ``@:0 B@:0`` power fields.
    A report needs at least one heater with its target (``T:21.3 /0.0``): a position (``C: X:0.0 ...``) or any
    other line gives ``{}``.

    >>> parse_temperatures("ok T:21.3 /0.0 B:21.3 /0.0")
    {'T': 21.3, 'B': 21.3}
    """
    if not _HEATER.search(text):
        return {}
    return {m.group("sensor"): float(m.group("now")) for m in _SENSOR.finditer(text)}


def parse_capabilities(lines: list[str]) -> dict[str, str]:
    """``M115`` output as a dict: ``FIRMWARE_NAME`` etc. from the first line, then ``Cap:NAME:VALUE`` lines.

    The first line may stand on an ``ok`` line, and its pairs may be apart by commas (Smoothieware).
    """
    caps: dict[str, str] = {}
    for line in lines:
        line = line.strip()
        if line.startswith("Cap:"):
            parts = line[4:].split(":", 1)
            caps[parts[0]] = parts[1] if len(parts) > 1 else ""
        elif "FIRMWARE_NAME:" in line:
            # KEY:value pairs apart by spaces (Marlin) or by commas (Smoothieware, with X- keys)
            for m in re.finditer(r"([A-Z][A-Z0-9_-]*):(.*?)(?=,?\s+[A-Z][A-Z0-9_-]*:|,?$)", line):
                caps[m.group(1)] = m.group(2).strip()
    return caps
