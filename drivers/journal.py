"""The per-run journal: append-only JSON lines, each flushed and fsync'd before the run goes on.

A run can be understood, and resumed, from its folder alone: :class:`ExposureStart` is on disk before the light
goes on and :class:`LayerDone` after it is off, so a crash at any point leaves a journal that says whether a layer
may have been exposed.

Every line is one record, a frozen dataclass of this module (:class:`Record`): ``{"event": ..., "t": ..., "utc":
..., <the record's fields>}``, the fields in the order the class declares them. The classes are the only place
the event names are spelled; the runner and the session write records, and whoever reads a journal (the resume,
``fab report``) gets them back from :func:`read_records` or :func:`scan_journal`. A record of an event this
version does not know reads as an :class:`UnknownRecord`; a field a record lacks takes its default where it has
one (fields added since the first journals have), and is an error where it has none.

A crash mid-append leaves a torn last line (part of a record, no line end). Reading ignores it, with a warning;
opening the journal to append again (a resume) first cuts it off and records what it held in a
:class:`JournalRepaired` record, so it never ends up in the middle, glued to the next record. A line that is not
JSON anywhere else is corruption, not a crash, and is an error.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import logging
import os
import pathlib
from typing import Any, ClassVar, Mapping

from drivers.errors import RunFolderError

log = logging.getLogger(__name__)

JOURNAL_FILE = "journal.jsonl"


# ---------------------------------------------------------------------------------------------- the records

class RecordError(ValueError):
    """A journal line that is JSON but not a record: no event name, or a known event without a field it needs."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class Record:
    """One journal record. ``t`` is the run's clock (s) and ``utc`` the wall time when it was written; both are
    None in a record not yet appended (:meth:`Journal.append` stamps them).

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
    outcome of reaching the board again after the link dropped (:meth:`drivers.client.GcodeClient.rescue`).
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


def _utc_now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds")


# ---------------------------------------------------------------------------------------------- writing

def _torn_tail(data: bytes) -> tuple[int, bytes]:
    """``(offset, tail)``: where the last line that lacks its line end starts, and its bytes (empty if none)."""
    if not data or data.endswith(b"\n"):
        return len(data), b""
    start = data.rfind(b"\n") + 1
    return start, data[start:]


class Journal:
    """Appends records to ``path``, each stamped with the clock time and the wall time (UTC).

    An existing journal whose last line is torn (a crash mid-append) is repaired first: a tail that is a whole
    JSON record only lacks its line end, which is added; anything else is cut off and kept, as text, in a
    :class:`JournalRepaired` record (with a warning in the log).
    """

    def __init__(self, path, clock):
        self.path = pathlib.Path(path)
        self.clock = clock
        self._file = open(self.path, "ab")
        self._repair()

    def _repair(self) -> None:
        with open(self.path, "rb") as f:
            data = f.read()
        offset, tail = _torn_tail(data)
        if not tail:
            return
        try:
            json.loads(tail)
        except ValueError:
            self._file.truncate(offset)
            text = tail.decode("utf-8", errors="replace")
            log.warning("%s: its last line was torn (a crash mid-write): cut off, kept in a %s record: %r",
                        self.path, JournalRepaired.EVENT, text[:200])
            self.append(JournalRepaired(torn_line=text, torn_bytes=len(tail)))
        else:
            self._write(b"\n")  # a whole record that only lost its line end

    def _write(self, data: bytes) -> None:
        self._file.write(data)
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, record: Record) -> Record:
        """Write ``record``, stamped with the time; returns the stamped record once it is on disk."""
        stamped = dataclasses.replace(record, t=round(self.clock.monotonic(), 6), utc=_utc_now())
        self._write((stamped.to_json() + "\n").encode("utf-8"))
        return stamped

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


# ---------------------------------------------------------------------------------------------- reading

def _objects(path: pathlib.Path) -> list[tuple[int, dict]]:
    """``(line number, object)`` of every record line; see :func:`read_journal`."""
    data = path.read_bytes()
    try:
        lines = data.decode("utf-8").split("\n")
    except UnicodeDecodeError as exc:
        offset, tail = _torn_tail(data)
        if exc.start < offset:
            raise RunFolderError(f"{path}: not UTF-8 text at byte {exc.start}: the journal is corrupt") from None
        lines = data[:offset].decode("utf-8").split("\n") + [tail.decode("utf-8", errors="replace")]
    torn = not data.endswith(b"\n") and bool(data)
    out = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
        except ValueError:
            obj = None
        if isinstance(obj, dict) and "event" in obj:
            out.append((i + 1, obj))
            continue
        if i == len(lines) - 1 and torn:
            log.warning("%s: ignoring its torn last line (a crash mid-write): %r", path, line[:200])
            break
        raise RunFolderError(f"{path}: line {i + 1} is not a journal record ({line[:60]!r}): the journal is "
                             "corrupt in the middle, not torn by a crash; it cannot be resumed")
    return out


def read_journal(path) -> list[dict]:
    """The journal's lines as JSON objects, as they are on disk. A torn last line (a crash mid-write) is ignored,
    with a warning. :func:`read_records` gives them as records.

    Raises
    ------
    RunFolderError
        If a line before the last is not a JSON object with an ``event`` (the file is corrupt), or the file is
        not UTF-8 text.
    FileNotFoundError
        If there is no journal.
    """
    return [obj for _, obj in _objects(pathlib.Path(path))]


def read_records(path) -> list[Record]:
    """The journal's records (:func:`read_journal`'s lines as :class:`Record` objects), for a resume.

    Raises
    ------
    RunFolderError
        As :func:`read_journal` does, and for a record that lacks a field it needs.
    FileNotFoundError
        If there is no journal.
    """
    path = pathlib.Path(path)
    records = []
    for number, obj in _objects(path):
        try:
            records.append(Record.from_json(obj))
        except RecordError as exc:
            raise RunFolderError(f"{path}: line {number}: {exc}: the journal is corrupt; it cannot be "
                                 "resumed") from None
    return records


@dataclasses.dataclass(frozen=True)
class JournalScan:
    """What :func:`scan_journal` could read: the records, and how many lines were not records."""

    records: tuple[Record, ...]
    unreadable_lines: int


def scan_journal(path) -> JournalScan:
    """Every record of a journal that can be read, for a report: a line that is not a record (torn, corrupt, or
    lacking a field) is counted, never fatal; bytes that are not UTF-8 are replaced.

    Raises
    ------
    OSError
        If the file cannot be read.
    """
    records, bad = [], 0
    for line in pathlib.Path(path).read_text(encoding="utf-8", errors="replace").splitlines():
        if line.strip():
            try:
                records.append(Record.from_json(line))
            except RecordError:
                bad += 1
    return JournalScan(tuple(records), bad)
