"""Write and read the design bundle (docs/bundle-format.md): the contract with everything after design."""

from __future__ import annotations

import csv
import io
import json
import pathlib
from dataclasses import dataclass

import numpy as np

from design.atomic import atomic_directory, check_replaceable, is_output_folder
from design.errors import DesignError
from design.obj import write_obj
from design.preview import render_preview_png
from design.render import render_pattern_svg

# every file of a bundle (docs/bundle-format.md); a folder holding anything else is not one, and is never replaced
BUNDLE_FILES = ("input.obj", "folded.obj", "pattern.obj", "hinges.csv", "report.json", "pattern.svg", "preview.png")
# keys of report.json that every bundle written by write_bundle has (fab.design_report.design_report)
_REPORT_KEYS = ("software_version", "units", "vertex_source", "metrics", "parameters")
# the columns of hinges.csv; length is written for people and not read
HINGE_COLUMNS = ("v0", "v1", "angle_rad", "length")


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def is_design_bundle(path) -> bool:
    """Whether ``path`` is a folder written by :func:`write_bundle`: its report.json, and no other files."""
    return is_output_folder(path, "report.json", lambda names, report: (
        isinstance(report, dict) and all(k in report for k in _REPORT_KEYS) and names <= set(BUNDLE_FILES)))


def check_bundle_target(out_dir, *, force: bool = False, keep=()) -> None:
    """Refuse ``out_dir`` unless it is missing, empty, or (with ``force``) a design bundle; see
    :func:`design.atomic.check_replaceable`. ``keep``: the input files, never inside ``out_dir``.

    Raises
    ------
    DesignError
        If writing the bundle there would replace a file, a foreign folder, an input, or (without ``force``)
        a bundle.
    """
    check_replaceable(out_dir, force=force, is_own=is_design_bundle, what="a design bundle", keep=keep)


def write_bundle(out_dir, design, report: dict, unit_mm: float = 1.0, *, force: bool = False,
                 keep=()) -> pathlib.Path:
    """Write every file of the bundle for ``design`` (a design.optimize.Design) atomically into ``out_dir``.

    An existing bundle there is replaced only with ``force``; anything else is never replaced
    (:func:`check_bundle_target`, ``keep``: the input files).

    Raises
    ------
    DesignError
        If ``out_dir`` may not be replaced, or cannot be written.
    """
    out_dir = pathlib.Path(out_dir)
    check_bundle_target(out_dir, force=force, keep=keep)
    with atomic_directory(out_dir) as tmp:
        write_obj(tmp / "input.obj", design.input.V, design.input.F, "cleaned input used by the solver")
        write_obj(tmp / "folded.obj", design.X, design.F, "folded shape made by the rigid panels")
        write_obj(tmp / "pattern.obj", design.P, design.F, "2D pattern, z = 0, front = +z")
        h = design.hinges
        write_hinges(tmp / "hinges.csv", np.column_stack([h.v0, h.v1]), h.angle_rad, h.length)
        (tmp / "report.json").write_text(json.dumps(_jsonable(report), indent=1))
        render_pattern_svg(tmp / "pattern.svg", design, unit_mm=unit_mm)
        render_preview_png(tmp / "preview.png", design, unit_mm=unit_mm)
    return out_dir



def write_hinges(path, hinge_v: np.ndarray, angle_rad: np.ndarray, length: np.ndarray) -> None:
    """Write hinges.csv: one row a hinge, its two vertex ids (k, 2), signed angle (k,) rad and length (k,)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(HINGE_COLUMNS)
        for (a, b), t, n in zip(np.asarray(hinge_v).tolist(), np.asarray(angle_rad).tolist(),
                                np.asarray(length).tolist()):
            w.writerow([int(a), int(b), repr(float(t)), repr(float(n))])


@dataclass(frozen=True)
class HingeTable:
    """hinges.csv as read: vertex ids (k, 2) int64, signed angles (k,) float64 rad, and the columns not read."""

    hinge_v: np.ndarray
    angle_rad: np.ndarray
    unread_columns: tuple[str, ...]


def parse_hinges(text: str, where, n_vertices: int) -> HingeTable:
    """Read the text of hinges.csv (columns :data:`HINGE_COLUMNS`; ``length`` and any other column is not read).

    Raises
    ------
    DesignError
        If the header lacks a column, a row is malformed, a hinge refers to a vertex past ``n_vertices``, or an
        angle is not below pi in magnitude.
    """
    reader = csv.DictReader(io.StringIO(text, newline=""))
    missing = {"v0", "v1", "angle_rad"} - set(reader.fieldnames or ())
    if missing:
        raise DesignError(f"{where}: header lacks {', '.join(sorted(missing))} (need {','.join(HINGE_COLUMNS)})")
    unread = tuple(c for c in reader.fieldnames if c not in HINGE_COLUMNS)
    rows = []
    for lineno, row in enumerate(reader, 2):
        try:
            rows.append((int(row["v0"]), int(row["v1"]), float(row["angle_rad"])))
        except (TypeError, ValueError) as exc:
            raise DesignError(f"{where}:{lineno}: malformed row {row}") from exc
    hv = np.array([r[:2] for r in rows], dtype=np.int64).reshape(-1, 2)
    ha = np.array([r[2] for r in rows], dtype=np.float64)
    if len(hv) and (hv.min() < 0 or hv.max() >= n_vertices):
        raise DesignError(f"{where}: a hinge refers to a vertex that pattern.obj does not have")
    if np.any(np.abs(ha) >= np.pi):
        raise DesignError(f"{where}: |angle_rad| must be below pi")
    return HingeTable(hinge_v=hv, angle_rad=ha, unread_columns=unread)


def write_bundle_arrays(out_dir, pattern: np.ndarray, faces: np.ndarray, folded: np.ndarray, hinge_v: np.ndarray,
                        hinge_angle_rad: np.ndarray, model_unit_mm: float = 1.0, extra_report: dict | None = None):
    """Write a bundle from arrays: pattern.obj, folded.obj, hinges.csv and report.json, into ``out_dir``
    (created if missing; files there are overwritten). No input.obj and no pictures: for patterns made by other
    means than :func:`design.optimize.design_surface` (tests, benchmarks, a pattern drawn by hand).

    Parameters
    ----------
    pattern : (n, 2) or (n, 3) float64, model units (z dropped).
    faces : (m, 3) int64, counter-clockwise seen from +z.
    folded : (n, 3) float64, the folded shape on the same faces.
    hinge_v : (k, 2) int64, hinge_angle_rad : (k,) float64, signed (positive = valley seen from the front).
    model_unit_mm : float, the report's ``units.model_unit_mm``.
    extra_report : dict, more keys of report.json (its ``vertex_source`` is the identity unless given here).
    """
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    P = np.zeros((len(pattern), 3))
    P[:, :2] = np.asarray(pattern)[:, :2]
    write_obj(out_dir / "pattern.obj", P, faces)
    write_obj(out_dir / "folded.obj", folded, faces)
    hv = np.asarray(hinge_v, dtype=np.int64).reshape(-1, 2)
    write_hinges(out_dir / "hinges.csv", hv, hinge_angle_rad, np.linalg.norm(P[hv[:, 0]] - P[hv[:, 1]], axis=1))
    report = {"units": {"model_unit_mm": float(model_unit_mm)}, "vertex_source": list(range(len(P)))}
    report.update(extra_report or {})
    (out_dir / "report.json").write_text(json.dumps(_jsonable(report), indent=1))
