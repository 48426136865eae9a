"""Pure parsing of what a host sends: the line envelope (``N<n> ... *<checksum>``) and G-code words.

Follows Marlin's ``GCodeQueue``: comments after ``;`` are dropped, leading spaces skipped, the checksum is the
XOR of every byte before the last ``*`` (the ``N<n> `` prefix included) and is written in decimal.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation

__all__ = ["checksum", "numbered", "Envelope", "parse_envelope", "parse_words", "clean"]

_N = re.compile(r"N\s*(-?\d+)")
_WORD = re.compile(r"([A-Z])\s*([-+]?(?:\d+\.?\d*|\.\d+))?")


def checksum(text: str) -> int:
    """XOR of the bytes of ``text`` (everything before ``*``), as Marlin computes it."""
    c = 0
    for b in text.encode("latin-1", "replace"):
        c ^= b
    return c


def numbered(n: int, command: str) -> str:
    """The line a host sends for ``command`` as line ``n``: ``N<n> <command>*<checksum>``."""
    body = f"N{n} {command}"
    return f"{body}*{checksum(body)}"


def clean(raw: str) -> str:
    """Drop the comment and surrounding whitespace (an empty result is a line Marlin ignores, with no ``ok``)."""
    return raw.split(";", 1)[0].strip()


@dataclass(frozen=True)
class Envelope:
    """A received line taken apart.

    ``number`` is the ``N`` prefix (None if absent; on an ``M110`` line the second ``N``, as in Marlin),
    ``given`` the checksum written after ``*`` (None if no ``*``; -1 if unreadable), ``computed`` the XOR of
    the bytes before the last ``*``, ``command`` the text between prefix and ``*``.
    """

    number: int | None
    given: int | None
    computed: int
    command: str
    is_m110: bool

    @property
    def checksum_ok(self) -> bool:
        return self.given == self.computed


def parse_envelope(line: str) -> Envelope:
    """Take a cleaned line apart (see :func:`clean`); never raises."""
    star = line.rfind("*")
    head = line if star < 0 else line[:star]
    given = None
    if star >= 0:
        m = re.match(r"\s*(\d+)", line[star + 1:])
        given = int(m.group(1)) if m else -1
    number = None
    command = head
    if head.startswith("N"):
        m = _N.match(head)
        if m:
            number = int(m.group(1))
            command = head[m.end():].strip()
    is_m110 = "M110" in head
    if number is not None and is_m110:
        m2 = re.search(r"N\s*(-?\d+)", command)
        if m2:
            number = int(m2.group(1))
    return Envelope(number, given, checksum(head), command.strip(), is_m110)


def parse_words(command: str) -> tuple[str, dict[str, Decimal | None]]:
    """Split ``G1 Z12.3 F300`` into ``("G1", {"Z": Decimal("12.3"), "F": Decimal("300")})``.

    The code is the first word (``""`` if the line does not start with a letter and a number); a parameter
    without a value maps to None. Decimal keeps ``Z0.05`` exact over hundreds of layers.
    """
    text = command.upper()
    words = [(m.group(1), m.group(2)) for m in _WORD.finditer(text)]
    if not words or words[0][1] is None:
        return "", {}
    letter, num = words[0]
    try:
        code = f"{letter}{int(Decimal(num))}" if Decimal(num) == int(Decimal(num)) else f"{letter}{num}"
    except InvalidOperation:
        return "", {}
    params: dict[str, Decimal | None] = {}
    for k, v in words[1:]:
        try:
            params[k] = None if v is None else Decimal(v)
        except InvalidOperation:
            params[k] = None
    return code, params
