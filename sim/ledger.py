"""What physically happened at the simulated printer: where Z was and when, when the light was on.

The ledger records the truth, not what the firmware believes: after a board reset Marlin reports Z:0.00 while
the plate stays where it was; the ledger keeps the real height. Heights are integer micrometres, times are
clock seconds (virtual or monotonic) of when the thing happened.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from typing import NamedTuple

__all__ = ["Event", "Exposure", "LightInterval", "Ledger", "EVENT_KINDS", "to_um"]

EVENT_KINDS = ("power_on", "boot", "connect", "disconnect", "homed", "z", "motion_aborted", "light_on",
               "light_off", "reset", "kill", "fatal", "restart")


def to_um(z_mm: float) -> int:
    """A height in mm as the ledger keeps it: whole micrometres."""
    return int(round(z_mm * 1000.0))


@dataclass(frozen=True)
class Event:
    """One physical event.

    ``kind``: power_on, boot (banner sent), connect, disconnect, homed, z (a move ended at ``z_um``),
    motion_aborted (a move cut short at ``z_um``), light_on (``power`` 1..255), light_off, reset (board reset;
    ``detail`` says why), kill (M112), fatal (firmware error), restart (M999).
    ``z_um`` is the physical height at ``t_s`` for every kind where the plate's height matters.
    """

    t_s: float
    kind: str
    z_um: int | None = None
    power: int | None = None
    detail: str = ""

    def to_dict(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v is not None and v != ""}


class Exposure(NamedTuple):
    """A light-on interval at one height: ``t_off`` is None while the light is still on."""

    z_um: int
    t_on: float
    t_off: float | None


class LightInterval(NamedTuple):
    """A light-on interval in full: the power, the height at switch-on and switch-off, and whether the plate
    moved while lit (an exposure during motion is a host bug: it forgot ``M400`` before the light)."""

    t_on: float
    t_off: float | None
    power: int
    z_on_um: int
    z_off_um: int | None
    moved: bool


class Ledger:
    """An append-only list of :class:`Event` with queries; ``to_json``/``from_json`` round-trip it."""

    def __init__(self, events: list[Event] | None = None):
        self.events: list[Event] = list(events or [])

    def add(self, t_s: float, kind: str, z_um: int | None = None, power: int | None = None,
            detail: str = "") -> Event:
        if kind not in EVENT_KINDS:
            raise ValueError(f"unknown ledger event kind {kind!r}")
        ev = Event(float(t_s), kind, z_um, power, detail)
        self.events.append(ev)
        return ev

    def of_kind(self, *kinds: str) -> list[Event]:
        return [e for e in self.events if e.kind in kinds]

    def z_reached(self) -> list[tuple[int, float]]:
        """``[(z_um, t_s), ...]``: every height a move (or homing) came to rest at, in order."""
        return [(e.z_um, e.t_s) for e in self.events if e.kind in ("z", "homed")]

    def homings(self) -> list[float]:
        return [e.t_s for e in self.events if e.kind == "homed"]

    def resets(self) -> list[float]:
        return [e.t_s for e in self.events if e.kind == "reset"]

    def emergency_stops(self) -> list[float]:
        return [e.t_s for e in self.events if e.kind == "kill"]

    def light_intervals(self) -> list[LightInterval]:
        """Every interval the light was on (a change of power while on does not split it)."""
        out, start, moved = [], None, False
        for e in self.events:
            if e.kind == "light_on" and start is None:
                start, moved = e, False
            elif e.kind in ("z", "motion_aborted", "homed") and start is not None:
                moved = moved or e.z_um != start.z_um
            elif e.kind == "light_off" and start is not None:
                out.append(LightInterval(start.t_s, e.t_s, start.power, start.z_um, e.z_um,
                                         moved or e.z_um != start.z_um))
                start = None
        if start is not None:
            out.append(LightInterval(start.t_s, None, start.power, start.z_um, None, moved))
        return out

    def exposures(self) -> list[Exposure]:
        """``[(z_um, t_on, t_off), ...]``: the light's on intervals with the height at switch-on."""
        return [Exposure(i.z_on_um, i.t_on, i.t_off) for i in self.light_intervals()]

    def z_at(self, t_s: float) -> int | None:
        """The plate's height at ``t_s`` as far as the ledger knows: that of the last event at or before ``t_s``
        that carries one (a move's end, a homing, a light switch, a reset...); None before the first.

        The ledger records where moves end, not where they begin: during a move that has not ended by ``t_s``
        this is still the height it started from.
        """
        z = None
        for e in self.events:
            if e.t_s > t_s:
                break
            if e.z_um is not None:
                z = e.z_um
        return z

    def moved_between(self, t0_s: float, t1_s: float) -> bool:
        """Whether the plate came to another height within ``(t0_s, t1_s]``: a move ended, homing finished or a
        move was cut short there, at a height other than :meth:`z_at` ``(t0_s)``."""
        z0 = self.z_at(t0_s)
        return any(e.kind in ("z", "homed", "motion_aborted") and t0_s < e.t_s <= t1_s and e.z_um != z0
                   for e in self.events)

    def light_is_on(self) -> bool:
        ivs = self.light_intervals()
        return bool(ivs) and ivs[-1].t_off is None

    def to_dict(self) -> dict:
        return {"format": "fab4d-sim-ledger/1", "events": [e.to_dict() for e in self.events],
                "exposures": [list(x) for x in self.exposures()]}

    def to_json(self, indent: int | None = 1) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> "Ledger":
        data = json.loads(text)
        return cls([Event(**e) for e in data["events"]])

    def save(self, path) -> None:
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.to_json())
            f.write("\n")
