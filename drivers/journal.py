"""The per-run journal: append-only JSON lines, each flushed and fsync'd before the run goes on.

A run can be understood, and resumed, from its folder alone: ``exposure_start`` is on disk before the light goes
on and ``layer_done`` after it is off, so a crash at any point leaves a journal that says whether a layer may have
been exposed.
"""

from __future__ import annotations

import datetime
import json
import os
import pathlib

JOURNAL_FILE = "journal.jsonl"


class Journal:
    """Appends events to ``path``; every record carries the event name, the clock time and the wall time (UTC)."""

    def __init__(self, path, clock):
        self.path = pathlib.Path(path)
        self.clock = clock
        self._file = open(self.path, "a", encoding="utf-8")

    def append(self, event: str, **fields) -> dict:
        record = {"event": event, "t": round(self.clock.monotonic(), 6),
                  "utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds"), **fields}
        self._file.write(json.dumps(record, sort_keys=False) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        return record

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


def read_journal(path) -> list[dict]:
    """The records of a journal; a torn last line (a crash mid-write) is dropped."""
    records = []
    lines = pathlib.Path(path).read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            if i == len(lines) - 1:
                break
            raise
    return records
