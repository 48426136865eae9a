"""The journal's records: one frozen dataclass per event a print run writes (:class:`Record` and its subclasses).

Every line of a run's ``journal.jsonl`` (:mod:`drivers.journal_file`) is one record: ``{"event": ..., "t": ...,
"utc": ..., <the record's fields>}``, the fields in the order the class declares them. These classes are the only
place the event names are spelled; the runner and the session write records, and whoever reads a journal (the
resume, ``fab report``) gets them back as records. A record of an event this version does not know reads as an
:class:`UnknownRecord`; a field a record lacks takes its default where it has one (fields added since the first
journals have), and is an error where it has none.

:class:`ExposureStart` is on disk before the light goes on and :class:`LayerDone` after it is off, so a crash at
any point leaves a journal that says whether a layer may have been exposed.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any, ClassVar, Mapping


class RecordError(ValueError):
    """A journal line that is JSON but not a record: no event name, or a known event without a field it needs."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class Record:
    """One journal record. ``t`` is the run's clock (s) and ``utc`` the wall time when it was written; both are
    None in a record not yet appended (:meth:`drivers.journal_file.Journal.append` stamps them).

    Subclasses declare their fields in the order they are written; ``OMIT_IF_NONE`` names the fields left out
    of the line when they are None (written only when they say something).
    """

    EVENT: ClassVar[str] = ""
    OMIT_IF_NONE: ClassVar[tuple[str, ...]] = ()

    t: float | None = None
    utc: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The record as its JSON object: ``event``, ``t``, ``utc``, then the fields in declaration order."""
        out: dict[str, Any] = {"event": self.EVENT, "t": self.t, "utc": self.utc}
        for f in dataclasses.fields(self)[2:]:
            value = getattr(self, f.name)
            if value is None and f.name in self.OMIT_IF_NONE:
                continue
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    def to_json(self) -> str:
        """The record as one line of JSON (without the line end)."""
        return json.dumps(self.to_dict())

    @staticmethod
    def from_json(data: str | Mapping[str, Any]) -> Record:
        """The record a journal line (its text, or the object it parses to) holds.

        Raises
        ------
        RecordError
            If it is not a JSON object with an ``event``, or lacks a field its record has no default for.
        """
        if isinstance(data, str):
            try:
                data = json.loads(data)
            except (ValueError, RecursionError) as exc:
                raise RecordError(f"not JSON ({exc})") from None
        if not isinstance(data, Mapping) or not isinstance(data.get("event"), str):
            raise RecordError("not a JSON object with an event name")
        cls = _BY_EVENT.get(data["event"])
        if cls is None:
            return UnknownRecord(event=data["event"], t=data.get("t"), utc=data.get("utc"),
                                 data={k: v for k, v in data.items() if k not in ("event", "t", "utc")})
        kwargs = {}
        for f in dataclasses.fields(cls):
            if f.name in data:
                value = data[f.name]
                value = tuple(value) if isinstance(value, list) else value
                if not _fits(f.type, value):
                    raise RecordError(f"a {cls.EVENT} record whose {f.name!r} is {value!r}, not {f.type}")
                kwargs[f.name] = value
            elif f.default is dataclasses.MISSING:
                raise RecordError(f"a {cls.EVENT} record without its {f.name!r}")
        return cls(**kwargs)


_TYPES = {"int": (int,), "float": (int, float), "str": (str,), "bool": (bool,)}


def _fits(annotation: str, value) -> bool:
    """Whether a value read from JSON has the type a record field is annotated with (``int | None``, ...)."""
    for name in annotation.split(" | "):
        if name == "None":
            if value is None:
                return True
        elif name == "tuple[int, ...]":
            if isinstance(value, tuple) and all(_fits("int", v) for v in value):
                return True
        elif name not in _TYPES:
            return True  # a mapping, or a type the reader does not check
        elif isinstance(value, _TYPES[name]) and (name == "bool" or not isinstance(value, bool)):
            return True
    return False


_BY_EVENT: dict[str, type[Record]] = {}


def _record(event: str, *, omit_if_none: tuple[str, ...] = ()):
    """Make the class a frozen record of ``event`` and register it for :meth:`Record.from_json`."""
    def register(cls):
        cls.EVENT = event
        cls.OMIT_IF_NONE = omit_if_none
        cls = dataclasses.dataclass(frozen=True, kw_only=True)(cls)
        _BY_EVENT[event] = cls
        return cls
    return register


@dataclasses.dataclass(frozen=True, kw_only=True)
class UnknownRecord(Record):
    """A record of an event this version does not know (a newer fab's): kept as it was read."""

    event: str
    data: Mapping[str, Any] = dataclasses.field(default_factory=dict)  # the fields besides event, t and utc

    def to_dict(self) -> dict[str, Any]:
        return {"event": self.event, "t": self.t, "utc": self.utc, **self.data}


# -- the run

@_record("run_start")
class RunStart(Record):
    """A new run begins: the job (by the hash of its job.yaml), its layer count, where it prints."""

    job_sha256: str
    layers: int
    port: str | None = None
    projector: str | None = None


@_record("resume")
class ResumeStart(Record):
    """A stopped run goes on from ``from_layer``; the stage is expected at one of ``expected_z_um``."""

    from_layer: int
    expected_z_um: tuple[int, ...] = ()
    port: str | None = None
    projector: str | None = None


@_record("connected")
class Connected(Record):
    """The handshake is done; ``booted``: the board sent ``start`` when the port opened."""

    booted: bool
    firmware: str = ""


@_record("board_reset")
class BoardResetSeen(Record):
    """The board reset (on the resume's port open): its position is lost."""

    detail: str = ""


@_record("refused")
class ResumeRefusal(Record):
    """The resume was refused after the port opened (``reason``: ``position``, and what the board reported)."""

    reason: str
    reported_um: int | None = None


@_record("adopted")
class Adopted(Record):
    """The resume takes the board's reported position as the journal's ``z_um``."""

    z_um: int
    reported_um: int


@_record("completed")
class Completed(Record):
    """Every layer of the job is done."""

    layers: int


@_record("stopped", omit_if_none=("rescue", "board_dwell_left_s"))
class Stopped(Record):
    """The run stopped: at which layer (None: before the first) and phase, why, and what the safe stop achieved.

    ``partial_exposure_s``: how long the interrupted layer's mask was lit (None: it was not). ``rescue``: the
    outcome of reaching the board again after the link dropped (:func:`drivers.safe_stop.rescue`).
    ``board_dwell_left_s``: the dwell the board had left of a board-bounded exposure when the stop began.
    """

    layer: int | None
    phase: str
    reason: str
    error: str
    partial_exposure_s: float | None = None
    projector_black: bool = False
    light_off: bool = False
    motion_stopped: bool = False
    emergency_stop: bool = False
    rescue: str | None = None
    board_dwell_left_s: float | None = None

    @classmethod
    def after(cls, exc: BaseException, **fields) -> Stopped:
        """The record of a stop caused by ``exc``: its message (or its type's name) as ``reason``, its type's name
        as ``error``; ``fields`` are the rest."""
        return cls(reason=str(exc) or type(exc).__name__, error=type(exc).__name__, **fields)



# -- between layers

@_record("paused")
class Paused(Record):
    before_layer: int


@_record("resumed")
class Resumed(Record):
    """The operator resumed a pause (not a run resumed from its folder: that is :class:`ResumeStart`)."""

    before_layer: int


@_record("operator_step")
class OperatorStep(Record):
    """The operator's step before a layer; ``answer``: ``asked``, or ``yes (--yes)`` when not asked."""

    layer: int
    text: str
    answer: str


@_record("operator_done")
class OperatorDone(Record):
    layer: int


# -- one layer

@_record("layer_begin")
class LayerBegin(Record):
    layer: int
    z_um: int
    exposure_s: float
    mask: str


@_record("home_start")
class HomeStart(Record):
    layer: int


@_record("homed")
class Homed(Record):
    layer: int
    z_um: int


@_record("move")
class Move(Record):
    """A move to ``z_um`` is sent (the stage may be anywhere between until :class:`AtZ`)."""

    layer: int
    z_um: int


@_record("at_z")
class AtZ(Record):
    layer: int
    z_um: int
    reported_um: int


@_record("exposure_start")
class ExposureStart(Record):
    """On disk before the light can be on."""

    layer: int


@_record("exposure_retry")
class ExposureRetry(Record):
    """A board-bounded attempt whose light-on was not acknowledged in time: no dose was given, it is made again."""

    layer: int
    attempt: int
    reason: str


@_record("exposure_end")
class ExposureEnd(Record):
    """The dose is complete and the light off; ``light``: ``board-bounded`` or ``host-timed``."""

    layer: int
    exposed_s: float
    light: str | None = None


@_record("layer_done")
class LayerDone(Record):
    """The layer is done: exposed, and the printer still where it was."""

    layer: int
    exposed_s: float


# -- the file

@_record("journal_repaired")
class JournalRepaired(Record):
    """The journal's torn last line (a crash mid-write), cut off when it was opened again, kept as text."""

    torn_line: str
    torn_bytes: int
