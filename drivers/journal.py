"""The per-run journal: append-only JSON lines, each flushed and fsync'd before the run goes on.

A run can be understood, and resumed, from its folder alone: ``exposure_start`` is on disk before the light goes
on and ``layer_done`` after it is off, so a crash at any point leaves a journal that says whether a layer may have
been exposed.

A crash mid-append leaves a torn last line (part of a record, no line end). Reading ignores it, with a warning;
opening the journal to append again (a resume) first cuts it off and records what it held in a
``journal_repaired`` record, so it never ends up in the middle, glued to the next record. A line that is not JSON
anywhere else is corruption, not a crash, and is an error.
"""

from __future__ import annotations

import datetime
import json
import logging
import os
import pathlib

from drivers.errors import RunFolderError

log = logging.getLogger(__name__)

JOURNAL_FILE = "journal.jsonl"


def _torn_tail(data: bytes) -> tuple[int, bytes]:
    """``(offset, tail)``: where the last line that lacks its line end starts, and its bytes (empty if none)."""
    if not data or data.endswith(b"\n"):
        return len(data), b""
    start = data.rfind(b"\n") + 1
    return start, data[start:]


class Journal:
    """Appends events to ``path``; every record carries the event name, the clock time and the wall time (UTC).

    An existing journal whose last line is torn (a crash mid-append) is repaired first: a tail that is a whole
    JSON record only lacks its line end, which is added; anything else is cut off and kept, as text, in a
    ``journal_repaired`` record (with a warning in the log).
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
            log.warning("%s: its last line was torn (a crash mid-write): cut off, kept in a journal_repaired "
                        "record: %r", self.path, text[:200])
            self.append("journal_repaired", torn_line=text, torn_bytes=len(tail))
        else:
            self._write(b"\n")  # a whole record that only lost its line end

    def _write(self, data: bytes) -> None:
        self._file.write(data)
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, event: str, **fields) -> dict:
        record = {"event": event, "t": round(self.clock.monotonic(), 6),
                  "utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds"), **fields}
        self._write((json.dumps(record, sort_keys=False) + "\n").encode("utf-8"))
        return record

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


def read_journal(path) -> list[dict]:
    """The records of a journal. A torn last line (a crash mid-write) is ignored, with a warning.

    Raises
    ------
    RunFolderError
        If a line before the last is not a JSON record (the file is corrupt), or the file is not UTF-8 text.
    FileNotFoundError
        If there is no journal.
    """
    path = pathlib.Path(path)
    data = path.read_bytes()
    try:
        lines = data.decode("utf-8").split("\n")
    except UnicodeDecodeError as exc:
        offset, tail = _torn_tail(data)
        if exc.start < offset:
            raise RunFolderError(f"{path}: not UTF-8 text at byte {exc.start}: the journal is corrupt") from None
        lines = data[:offset].decode("utf-8").split("\n") + [tail.decode("utf-8", errors="replace")]
    torn = not data.endswith(b"\n") and bool(data)
    records = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except ValueError:
            record = None
        if isinstance(record, dict) and "event" in record:
            records.append(record)
            continue
        if i == len(lines) - 1 and torn:
            log.warning("%s: ignoring its torn last line (a crash mid-write): %r", path, line[:200])
            break
        raise RunFolderError(f"{path}: line {i + 1} is not a journal record ({line[:60]!r}): the journal is "
                             "corrupt in the middle, not torn by a crash; it cannot be resumed")
    return records
