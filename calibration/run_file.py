"""The calibration run file (RUN.yaml): what was printed and every angle measured on it.

A run file is written once by ``plan`` and then only grows: each ``record`` appends measurements. Every write
rewrites the whole file atomically (temp file, fsync, rename) under an exclusive lock, and checks before the
rename that all earlier records are still there, unchanged; a process killed at any point leaves the file as it
was before or after one complete append, never torn.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import logging
import math
import os
import pathlib
from dataclasses import dataclass
from typing import Iterable, Sequence

import yaml

from calibration.atomic_write import atomic_write
from calibration.config_keys import check_keys, closest, integer, load_yaml, number, parse_yaml, text
from calibration.errors import CalibrationError

log = logging.getLogger(__name__)

SCHEMA_VERSION = 1
KIND = "fab4d-calibration-run"
DIRECTIONS = ("valley", "mountain")
MARKER_DICTIONARY = "DICT_4X4_50"
MARKERS_IN_DICTIONARY = 50

_TOP_REQUIRED = ["schema_version", "kind", "run_id", "h_mm", "d_mm", "marker", "hinges"]
_TOP_OPTIONAL = ["created", "operator", "film", "resin", "h_measures", "d_measures", "layer_thickness_um",
                 "exposure_s", "oven_temp_c", "oven_time_s", "coupon", "notes", "records"]
_HINGE_KEYS = ["id", "width_mm", "direction", "markers", "replicate", "slot"]
_RECORD_REQUIRED = ["hinge"]
_RECORD_OPTIONAL = ["angle_rad", "angle_deg", "width_mm", "source", "time", "quality", "direction_ok", "note"]


@dataclass(frozen=True)
class HingeSpec:
    """One hinge of a coupon: its designed width, fold direction and the ids of its two panels' markers."""

    id: int
    width_mm: float
    direction: str
    markers: tuple[int, int]
    replicate: int = 0
    slot: int = 0


@dataclass(frozen=True)
class Record:
    """One measurement of one hinge: the fold angle (radians, signed: + valley) and, if measured, its printed width."""

    hinge: int
    angle_rad: float
    width_mm: float | None = None
    source: str = "manual"
    time: str = ""
    quality: dict | None = None
    note: str | None = None


@dataclass(frozen=True)
class Run:
    """A validated run file."""

    path: str
    run_id: str
    h_mm: float
    d_mm: float
    marker_side_mm: float
    hinges: tuple[HingeSpec, ...]
    records: tuple[Record, ...]
    meta: dict

    def hinge(self, hinge_id: int) -> HingeSpec:
        for h in self.hinges:
            if h.id == hinge_id:
                return h
        raise CalibrationError(f"{self.path}: no hinge {hinge_id} in this run (hinges 0-{len(self.hinges) - 1})")

    def hinge_of_marker(self) -> dict[int, tuple[HingeSpec, int]]:
        """marker id -> (hinge, 0 for panel A / 1 for panel B)."""
        return {m: (h, i) for h in self.hinges for i, m in enumerate(h.markers)}


# ---------------------------------------------------------------------------------------------- reading
def _angle_of(d: dict, where: str) -> float:
    """Angle in radians from a mapping holding angle_rad or angle_deg; refuses a bare 'angle'."""
    if "angle" in d:
        raise CalibrationError(f"{where}: 'angle' has no unit; write angle_deg or angle_rad")
    if ("angle_rad" in d) == ("angle_deg" in d):
        raise CalibrationError(f"{where}: expected exactly one of angle_deg or angle_rad")
    if "angle_rad" in d:
        return number(d["angle_rad"], f"{where}: angle_rad", lo=-math.pi, hi=math.pi, what="an angle in radians")
    return math.radians(number(d["angle_deg"], f"{where}: angle_deg", lo=-180, hi=180, what="an angle in degrees"))


def parse_record(d, where: str) -> Record:
    if isinstance(d, dict) and "angle" in d:
        raise CalibrationError(f"{where}: 'angle' has no unit; write angle_deg or angle_rad")
    d = check_keys(d, where, _RECORD_REQUIRED, _RECORD_OPTIONAL)
    w = d.get("width_mm")
    q = d.get("quality")
    if q is not None and not isinstance(q, dict):
        raise CalibrationError(f"{where}: quality: expected a mapping, found {q!r}")
    return Record(hinge=integer(d["hinge"], f"{where}: hinge", lo=0), angle_rad=_angle_of(d, where),
                  width_mm=None if w is None else number(w, f"{where}: width_mm", lo=0, lo_open=True,
                                                         what="a measured width in mm"),
                  source=text(d.get("source", "manual"), f"{where}: source") or "manual",
                  time=text(d.get("time", ""), f"{where}: time") or "", quality=q,
                  note=text(d.get("note"), f"{where}: note"))


def _parse(data, where: str) -> Run:
    d = check_keys(data, where, _TOP_REQUIRED, _TOP_OPTIONAL)
    ver = integer(d["schema_version"], f"{where}: schema_version", lo=1)
    if ver != SCHEMA_VERSION:
        raise CalibrationError(f"{where}: schema_version {ver} is not supported (expected {SCHEMA_VERSION})")
    if d["kind"] != KIND:
        raise CalibrationError(f"{where}: kind is {d['kind']!r}, expected {KIND!r}")
    m = check_keys(d["marker"], f"{where}: marker", ["dictionary", "side_mm"])
    if m["dictionary"] != MARKER_DICTIONARY:
        raise CalibrationError(f"{where}: marker.dictionary: expected {MARKER_DICTIONARY}, found {m['dictionary']!r}")
    side = number(m["side_mm"], f"{where}: marker.side_mm", lo=0, lo_open=True, what="a marker side in mm")
    if not isinstance(d["hinges"], list) or not d["hinges"]:
        raise CalibrationError(f"{where}: hinges: expected a non-empty list")
    hinges = []
    for i, h in enumerate(d["hinges"]):
        hw = f"{where}: hinges[{i}]"
        h = check_keys(h, hw, ["id", "width_mm", "direction", "markers"], ["replicate", "slot"])
        hid = integer(h["id"], f"{hw}.id", lo=0)
        if hid != i:
            raise CalibrationError(f"{hw}.id: expected {i} (hinges are numbered in order), found {hid}")
        if h["direction"] not in DIRECTIONS:
            hint = closest(h["direction"], DIRECTIONS)
            raise CalibrationError(f"{hw}.direction: expected valley or mountain, found {h['direction']!r}"
                                   + (f"; did you mean '{hint}'?" if hint else ""))
        if h["markers"] != [2 * i, 2 * i + 1]:
            raise CalibrationError(f"{hw}.markers: expected [{2 * i}, {2 * i + 1}] (hinge k has markers 2k, 2k+1), "
                                   f"found {h['markers']!r}")
        hinges.append(HingeSpec(id=hid, width_mm=number(h["width_mm"], f"{hw}.width_mm", lo=0, lo_open=True,
                                                        what="a hinge width in mm"),
                                direction=h["direction"], markers=(2 * i, 2 * i + 1),
                                replicate=integer(h.get("replicate", 0), f"{hw}.replicate", lo=0),
                                slot=integer(h.get("slot", i), f"{hw}.slot", lo=0)))
    recs = d.get("records") or []
    if not isinstance(recs, list):
        raise CalibrationError(f"{where}: records: expected a list, found {type(recs).__name__}")
    records = tuple(parse_record(r, f"{where}: records[{i}]") for i, r in enumerate(recs))
    for i, r in enumerate(records):
        if r.hinge >= len(hinges):
            raise CalibrationError(f"{where}: records[{i}].hinge: no hinge {r.hinge} (hinges 0-{len(hinges) - 1})")
    meta = {k: d.get(k) for k in _TOP_OPTIONAL if k not in ("records",)}
    for k, unit in (("exposure_s", "seconds"), ("oven_temp_c", "degrees C"), ("oven_time_s", "seconds"),
                    ("layer_thickness_um", "micrometres")):
        if meta[k] is not None:
            meta[k] = number(meta[k], f"{where}: {k}", lo=0, what=f"a number in {unit} (or null)")
    for k in ("created", "operator", "film", "resin", "h_measures", "d_measures", "notes"):
        meta[k] = text(meta[k], f"{where}: {k}")
    return Run(path=where, run_id=str(d["run_id"]),
               h_mm=number(d["h_mm"], f"{where}: h_mm", lo=0, lo_open=True, what="a film thickness in mm"),
               d_mm=number(d["d_mm"], f"{where}: d_mm", lo=0, lo_open=True, what="a resin thickness in mm"),
               marker_side_mm=side, hinges=tuple(hinges), records=records, meta=meta)


def _read_raw(path: pathlib.Path):
    return load_yaml(path, "run file")


def load_run(path: str | os.PathLike) -> Run:
    """Read and validate a run file.

    Raises
    ------
    CalibrationError
        Naming the file and key: unknown keys (with a did-you-mean), negative widths, angles without a unit...
    """
    path = pathlib.Path(path)
    return _parse(_read_raw(path), str(path))


# ---------------------------------------------------------------------------------------------- writing
def _dump(doc: dict) -> str:
    return ("# fab4d calibration run: written by `fab calibrate plan`, grown by `record` and `measure`.\n"
            "# angles: angle_rad (radians) or angle_deg (degrees); lengths in mm; + = valley seen from the front\n"
            + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True))


def check_new_run_target(path: str | os.PathLike, *, overwrite: bool = False) -> None:
    """Refuse to plan a run at ``path`` where that would destroy something: any existing file without
    ``overwrite``; with it, anything but a run file that holds no records yet (a run file that holds
    records is never overwritten, by any command or flag).

    Raises
    ------
    CalibrationError
        Naming the file and why it stays.
    """
    path = pathlib.Path(path)
    if not os.path.lexists(path):
        return
    if path.is_dir():
        raise CalibrationError(f"{path}: is a folder; give the run file's name, e.g. {path / 'run1.yaml'}")
    if not overwrite:
        raise CalibrationError(f"{path}: run file exists; refusing to overwrite measurements (choose a new name)")
    try:
        run = load_run(path)
    except CalibrationError:
        raise CalibrationError(f"{path}: exists and is not a run file; --force replaces only a run file that "
                               f"holds no records (choose a new name)") from None
    if run.records:
        raise CalibrationError(f"{path}: the run holds {len(run.records)} recorded angle(s); a run file with "
                               f"records is never overwritten, not even with --force (choose a new name)")


def write_new_run(path: str | os.PathLike, doc: dict, *, overwrite: bool = False) -> Run:
    """Validate ``doc`` as a run file and write it atomically; never overwrites a run holding records
    (:func:`check_new_run_target`).

    Raises
    ------
    CalibrationError
        If ``doc`` is not a valid run, or ``path`` may not be overwritten.
    """
    path = pathlib.Path(path)
    run = _parse(doc, str(path))
    check_new_run_target(path, overwrite=overwrite)
    atomic_write(path, _dump(doc))
    return run


@contextlib.contextmanager
def _locked(path: pathlib.Path):
    """Hold an exclusive lock on the run file itself for the length of one read-check-replace.

    No lock file is made: the lock is an flock on the file. A writer replaces the file (a new inode), so one
    that waited on the old file finds, once it holds the lock, that ``path`` is another file now, and locks
    that one instead. Closing the descriptor releases the lock, also when the process is killed.

    Raises
    ------
    CalibrationError
        If the run file does not exist or cannot be opened.
    """
    while True:
        if path.is_dir():
            raise CalibrationError(f"{path}: is a folder, not a run file")
        try:
            fd = os.open(path, os.O_RDONLY)
        except OSError as e:
            raise CalibrationError(f"{path}: cannot read run file ({e.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            held, now = os.fstat(fd), os.stat(path)
            if (held.st_dev, held.st_ino) == (now.st_dev, now.st_ino):
                break
        except FileNotFoundError:
            pass  # replaced and not yet there again: try once more
        except BaseException:
            os.close(fd)
            raise
        os.close(fd)
    try:
        yield
    finally:
        os.close(fd)


def _remove_stale_temps(path: pathlib.Path) -> None:
    """Temp files of writers killed mid-write; safe to delete while holding the lock."""
    for tmp in path.parent.glob(f".{path.name}.*.tmp"):
        log.info("removing %s, left by an interrupted write", tmp)
        tmp.unlink(missing_ok=True)


def record_to_dict(r: Record) -> dict:
    """The YAML mapping of a record; the angle is kept in radians, as measured."""
    d = {"hinge": r.hinge, "angle_rad": r.angle_rad}
    if r.width_mm is not None:
        d["width_mm"] = r.width_mm
    d["source"], d["time"] = r.source, r.time
    if r.quality is not None:
        d["quality"] = r.quality
    if r.note is not None:
        d["note"] = r.note
    return d


def append_records(path: str | os.PathLike, records: Sequence[Record]) -> Run:
    """Append ``records`` to the run file at ``path``: all of them or none, atomically.

    Raises
    ------
    CalibrationError
        If the run file is invalid or a record names a hinge the run does not have.
    """
    path = pathlib.Path(path)
    with _locked(path):
        _remove_stale_temps(path)
        doc = _read_raw(path)
        before = _parse(doc, str(path))
        for r in records:
            before.hinge(r.hinge)
        doc.setdefault("records", None)
        doc["records"] = list(doc["records"] or []) + [record_to_dict(r) for r in records]
        text_out = _dump(doc)
        after = _parse(parse_yaml(text_out, path, "run file"), str(path))
        # append-only: everything recorded before must come back unchanged
        if after.records[:len(before.records)] != before.records or len(after.records) != len(before.records) + len(records):
            raise RuntimeError(f"{path}: refusing a write that would change earlier records")
        atomic_write(path, text_out)
    log.info("%s: recorded %d measurement(s), %d in all", path, len(records), len(after.records))
    return after


def new_run_doc(*, run_id: str, created: str, widths_mm: Iterable[float], directions: Sequence[str],
                replicates: int, h_mm: float, d_mm: float, marker_side_mm: float, slots: Sequence[int],
                extra: dict | None = None) -> dict:
    """The mapping of a freshly planned run: hinge k for each (replicate, width, direction), in that order."""
    hinges = []
    for rep in range(replicates):
        for w in widths_mm:
            for direction in directions:
                k = len(hinges)
                hinges.append({"id": k, "width_mm": float(w), "direction": direction, "markers": [2 * k, 2 * k + 1],
                               "replicate": rep, "slot": int(slots[k]) if k < len(slots) else k})
    doc = {"schema_version": SCHEMA_VERSION, "kind": KIND, "run_id": run_id, "created": created,
           "operator": None, "film": None, "resin": None, "h_mm": float(h_mm), "d_mm": float(d_mm),
           "exposure_s": None, "oven_temp_c": None, "oven_time_s": None,
           "marker": {"dictionary": MARKER_DICTIONARY, "side_mm": float(marker_side_mm)}}
    doc.update(extra or {})
    doc["hinges"] = hinges
    doc["records"] = []
    return doc


def as_dict(h: HingeSpec) -> dict:
    return dataclasses.asdict(h)
