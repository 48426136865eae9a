"""Measurements typed into a spreadsheet, as records for a run file: ``fab calibrate record --csv``.

The CSV has a header naming its columns: hinge, angle_deg or angle_rad (one of them, never a bare "angle"),
optionally width_mm and note. Each row becomes a :class:`calibration.run_file.Record`, checked as the run file
checks its own; :func:`calibration.run_file.append_records` adds them.
"""

from __future__ import annotations

import csv
import io
import os
import pathlib

from calibration.config_keys import closest, read_text
from calibration.errors import CalibrationError
from calibration.run_file import Record, parse_record


def read_records_csv(path: str | os.PathLike, *, source: str, time: str) -> list[Record]:
    """Records from a CSV with a header: hinge, angle_deg or angle_rad, optional width_mm and note.

    Raises
    ------
    CalibrationError
        For a file that is not UTF-8 text, a missing, unknown or repeated column (with a did-you-mean), a bare
        'angle' column, a value in a column the header does not name (it would be dropped unread), or a bad
        value (naming the line).
    """
    path = pathlib.Path(path)
    reader = csv.reader(io.StringIO(read_text(path, "CSV file"), newline=""))
    try:
        rows = list(reader)
    except csv.Error as e:
        raise CalibrationError(f"{path}:{reader.line_num}: not a CSV file ({e})") from None
    cols = [c.strip() for c in (rows[0] if rows else [])]
    if "angle" in cols:
        raise CalibrationError(f"{path}: column 'angle' has no unit; name it angle_deg or angle_rad")
    known = ["hinge", "angle_deg", "angle_rad", "width_mm", "note"]
    for c in cols:
        if c and c not in known:
            hint = closest(c, known)
            raise CalibrationError(f"{path}: unknown column '{c}'" + (f"; did you mean '{hint}'?" if hint
                                                                       else f"; expected {', '.join(known)}"))
    twice = sorted({c for c in cols if c and cols.count(c) > 1})
    if twice:
        raise CalibrationError(f"{path}: column '{twice[0]}' appears twice; keep one")
    if "hinge" not in cols or ("angle_deg" in cols) == ("angle_rad" in cols):
        raise CalibrationError(f"{path}: expected columns hinge and one of angle_deg / angle_rad, found {cols}")
    out = []
    for lineno, values in enumerate(rows[1:], start=2):
        if not any(v.strip() for v in values):
            continue  # a blank line, or a row of empty cells as spreadsheets leave
        where = f"{path}:{lineno}"
        # a value no column names (past the header's end, or under an unnamed column) would be dropped unread
        stray = [i for i, v in enumerate(values) if v.strip() and (i >= len(cols) or not cols[i])]
        if stray:
            raise CalibrationError(f"{where}: value {values[stray[0]].strip()!r} in column {stray[0] + 1}, which "
                                   f"the header does not name ({', '.join(c for c in cols if c)})")
        row = {c: v.strip() for c, v in zip(cols, values) if c}
        d = {"hinge": _csv_num(row.get("hinge", ""), where, "hinge", int), "source": source, "time": time}
        for k in ("angle_deg", "angle_rad", "width_mm"):
            if row.get(k, "") != "":
                d[k] = _csv_num(row[k], where, k, float)
        if row.get("note"):
            d["note"] = row["note"]
        out.append(parse_record(d, where))
    if not out:
        raise CalibrationError(f"{path}: no rows")
    return out


def _csv_num(s, where, key, kind):
    try:
        return kind(s)
    except (TypeError, ValueError):
        raise CalibrationError(f"{where}: {key}: expected {'an integer' if kind is int else 'a number'}, "
                               f"found {s!r}") from None
