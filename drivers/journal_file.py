"""A run's journal file, ``journal.jsonl``: append-only JSON lines (:mod:`drivers.journal`'s records), each flushed
and fsync'd before the run goes on.

A crash mid-append leaves a torn last line (part of a record, no line end). Reading ignores it, with a warning;
opening the journal to append again (a resume) first cuts it off and records what it held in a
:class:`drivers.journal.JournalRepaired` record, so it never ends up in the middle, glued to the next record. A
line that is not JSON anywhere else is corruption, not a crash, and is an error.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import logging
import os
import pathlib

from drivers.errors import RunFolderError
from drivers.journal import JournalRepaired, Record, RecordError

log = logging.getLogger(__name__)

JOURNAL_FILE = "journal.jsonl"


def _utc_now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds")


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
