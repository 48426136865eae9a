"""Fault injection: a small spec language, parsed once, and a seeded plan the firmware consults per line.

Grammar (docs/sim.md has the full story)::

    spec     := item ("," item)*          (whitespace around items is ignored; "" means no faults)
    item     := KIND ":" RATIO [":" DUR]  every received line suffers KIND with probability RATIO
              | KIND "@" AT [":" DUR]     the AT-th received line (or the instant AT seconds) suffers KIND
              | AT [":" DUR]              one more AT for the KIND of the item before (checksum@5,7,9)
    AT       := INT >= 1                  count of non-empty lines the firmware has read, resends included
              | NUMBER "s"                clock seconds after power-on (the first open)
    DUR      := NUMBER ("s" | "ms")       only for busy (default 5s) and stall (default 30s)
    KIND     := checksum | lost_ok | resend_no_ok | busy | stall | reset | disconnect | fatal

Every trigger fires once. Each ratio KIND draws from its own random stream seeded by (seed, KIND), one draw per
received line, so adding a fault to a spec does not move the others.
"""

from __future__ import annotations

import difflib
import random
import re
from dataclasses import dataclass, field

from sim.errors import SimError

__all__ = ["KINDS", "FaultSpec", "FaultPlan", "parse_faults"]

KINDS = ("checksum", "lost_ok", "resend_no_ok", "busy", "stall", "reset", "disconnect", "fatal")
DEFAULT_DURATION_S = {"busy": 5.0, "stall": 30.0}
TIMED_KINDS = ("stall", "reset", "disconnect", "fatal")

_NUM = r"(?:\d+\.?\d*|\.\d+)"
_DUR = re.compile(rf"^({_NUM})(s|ms)$")
_AT = re.compile(rf"^(?:(\d+)|({_NUM})s)$")


@dataclass(frozen=True)
class FaultSpec:
    """A parsed spec: ``ratios[kind] = (p, duration_s)``, ``at_lines[kind] = {line_count: duration_s}``,
    ``at_times = ((t_s, kind, duration_s), ...)`` sorted by time. ``text`` is the spec as given."""

    text: str = ""
    ratios: dict = field(default_factory=dict)
    at_lines: dict = field(default_factory=dict)
    at_times: tuple = ()


def _bad(token: str, why: str) -> SimError:
    return SimError(f"bad fault spec token {token!r}: {why}")


def _kind(name: str, token: str) -> str:
    if name not in KINDS:
        near = difflib.get_close_matches(name, KINDS, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else f" (known: {', '.join(KINDS)})"
        raise _bad(token, f"unknown fault {name!r}{hint}")
    return name


def _duration(kind: str, text: str | None, token: str) -> float | None:
    if text is None:
        return DEFAULT_DURATION_S.get(kind)
    if kind not in DEFAULT_DURATION_S:
        raise _bad(token, f"{kind} takes no duration (only busy and stall do)")
    m = _DUR.match(text)
    if not m:
        raise _bad(token, f"duration {text!r} is not a number followed by s or ms")
    value = float(m.group(1))
    return value / 1000.0 if m.group(2) == "ms" else value


def parse_faults(spec: str | None) -> FaultSpec:
    """Parse a fault spec (see the module docstring).

    Raises
    ------
    SimError
        Naming the first bad token: unknown kind, ratio outside [0, 1], line count < 1, a duration on a kind
        that has none, seconds on a kind that only makes sense per line.
    """
    text = (spec or "").strip()
    ratios, at_lines, at_times = {}, {}, []
    last_at_kind = None
    if not text:
        return FaultSpec()
    for raw in text.split(","):
        token = raw.strip()
        if not token:
            raise _bad(raw, "empty item (two commas in a row, or a trailing comma)")
        if token[0].isdigit() or token[0] == ".":
            if last_at_kind is None:
                raise _bad(token, "a bare position must follow a KIND@... item")
            kind, rest = last_at_kind, token
            form = "@"
        else:
            m = re.match(r"^([a-z_]+)\s*([:@])\s*(.*)$", token)
            if not m:
                raise _bad(token, "expected KIND:RATIO or KIND@POSITION")
            kind, form, rest = _kind(m.group(1), token), m.group(2), m.group(3)
        main, _, dur_text = rest.partition(":")
        dur = _duration(kind, dur_text if _ else None, token)
        if form == ":":
            last_at_kind = None
            try:
                p = float(main)
            except ValueError:
                raise _bad(token, f"ratio {main!r} is not a number") from None
            if not 0.0 <= p <= 1.0:
                raise _bad(token, f"ratio {p} is outside [0, 1]")
            ratios[kind] = (p, dur)
            continue
        last_at_kind = kind
        m = _AT.match(main)
        if not m:
            raise _bad(token, f"position {main!r} is not a line count (5) nor seconds (12.5s)")
        if m.group(1) is not None:
            k = int(m.group(1))
            if k < 1:
                raise _bad(token, "line counts start at 1")
            at_lines.setdefault(kind, {})[k] = dur
        else:
            if kind not in TIMED_KINDS:
                raise _bad(token, f"{kind} happens to a line, give a line count (seconds only for "
                                  f"{', '.join(TIMED_KINDS)})")
            at_times.append((float(m.group(2)), kind, dur))
    at_times.sort(key=lambda x: (x[0], KINDS.index(x[1])))
    return FaultSpec(text, ratios, at_lines, tuple(at_times))


class FaultPlan:
    """The faults a run will suffer: consulted once per received line, in order."""

    def __init__(self, spec: FaultSpec | str | None, seed: int = 0):
        self.spec = spec if isinstance(spec, FaultSpec) else parse_faults(spec)
        self.seed = int(seed)
        self._rngs = {k: random.Random(f"fab4d-sim:{self.seed}:{k}") for k in self.spec.ratios}
        self._fired: set = set()

    def for_line(self, count: int) -> dict[str, float | None]:
        """The faults for the ``count``-th received line: ``{kind: duration_s or None}``."""
        hit: dict[str, float | None] = {}
        for kind in KINDS:
            if kind in self._rngs:
                p, dur = self.spec.ratios[kind]
                if self._rngs[kind].random() < p:
                    hit[kind] = dur
            lines = self.spec.at_lines.get(kind)
            if lines and count in lines and (kind, count) not in self._fired:
                self._fired.add((kind, count))
                hit[kind] = lines[count]
        return hit

    def timed(self) -> tuple:
        """``((t_s, kind, duration_s), ...)`` to be scheduled on the clock."""
        return self.spec.at_times
