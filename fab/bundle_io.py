"""Read a design bundle (docs/bundle-format.md) without importing ``design``: OBJ, hinges.csv, report.json.

The pattern is returned in millimetres (``report.json`` ``units.model_unit_mm``), faces in file order.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import pathlib
from dataclasses import dataclass

import numpy as np

from fab.errors import FabError

log = logging.getLogger(__name__)

# the columns of hinges.csv (docs/bundle-format.md); length is written for people and not read
HINGE_COLUMNS = ("v0", "v1", "angle_rad", "length")


@dataclass(frozen=True)
class Bundle:
    """A design bundle in millimetres.

    Attributes
    ----------
    pattern_mm : (n, 2) float64, the flat pattern (z dropped), front = +z, faces counter-clockwise.
    folded_mm : (n_f, 3) float64, vertices of folded.obj (same faces as the pattern).
    faces : (m, 3) int64, shared by pattern and folded.
    hinge_v : (k, 2) int64, pattern vertex ids of each hinge (hinges.csv order).
    hinge_angle_rad : (k,) float64, signed fold angle (positive = valley seen from the front).
    model_unit_mm : float
    report : dict, report.json as read.
    """

    path: pathlib.Path
    pattern_mm: np.ndarray
    folded_mm: np.ndarray
    faces: np.ndarray
    hinge_v: np.ndarray
    hinge_angle_rad: np.ndarray
    model_unit_mm: float
    report: dict


def read_obj(path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) and triangles (m, 3) of an OBJ file, vertex order kept (polygons fan-triangulated).

    Raises
    ------
    FabError
        If the file is missing or malformed.
    """
    from fab.text_files import read_text

    path = pathlib.Path(path)
    text = read_text(path, "mesh")
    verts, faces = [], []
    for lineno, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        try:
            if parts[0] == "v":
                verts.append([float(x) for x in parts[1:4]] + [0.0] * (3 - len(parts[1:4])))
            elif parts[0] == "f":
                ids = [int(p.split("/")[0]) for p in parts[1:]]
                ids = [i - 1 if i > 0 else len(verts) + i for i in ids]
                for j in range(1, len(ids) - 1):
                    faces.append([ids[0], ids[j], ids[j + 1]])
        except ValueError as exc:
            raise FabError(f"{path}:{lineno}: malformed line {line.strip()!r}") from exc
    V = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    bad = ~np.isfinite(V).all(axis=1)
    if bad.any():
        raise FabError(f"{path}: vertex {int(np.flatnonzero(bad)[0]) + 1} has a non-finite coordinate (nan or inf)")
    if len(F) and (F.min() < 0 or F.max() >= len(V)):
        raise FabError(f"{path}: a face refers to a vertex that does not exist")
    return V, F


def write_obj(path, V, F) -> None:
    """Write vertices and triangles as OBJ (1-based), 9 significant digits."""
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in np.asarray(V, float).reshape(-1, 3)]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(F, int)]
    pathlib.Path(path).write_text("\n".join(lines) + "\n")


def read_bundle(path) -> Bundle:
    """Read pattern.obj, folded.obj, hinges.csv and report.json from a bundle directory.

    Raises
    ------
    FabError
        If a file is missing or malformed, or the files disagree (face lists, vertex ids).
    """
    path = pathlib.Path(path)
    if not path.is_dir():
        raise FabError(f"design bundle {path} is not a directory")
    from fab.text_files import load_json_object

    report = load_json_object(path / "report.json", "bundle report")
    units = report.get("units", {})
    unit = units.get("model_unit_mm", 1.0) if isinstance(units, dict) else None
    if isinstance(unit, bool) or not isinstance(unit, (int, float)) or not 0 < unit < math.inf:
        raise FabError(f"{path / 'report.json'}: units.model_unit_mm must be a positive number, got {unit!r}")
    unit = float(unit)
    P, F = read_obj(path / "pattern.obj")
    Vf, Ff = read_obj(path / "folded.obj")
    if len(F) == 0:
        raise FabError(f"{path / 'pattern.obj'}: no faces")
    if Ff.shape != F.shape:
        raise FabError(f"{path}: folded.obj has {len(Ff)} faces, pattern.obj {len(F)}; they must match")
    if np.ptp(P[:, 2]) > 1e-6 * max(np.ptp(P[:, :2]), 1e-12):
        raise FabError(f"{path / 'pattern.obj'}: the pattern is not planar (z varies)")
    # folded.obj may share pattern vertex ids (same vertex count) or input ids; map through faces
    if len(Vf) != len(P):
        Vf2 = np.zeros((len(P), 3))
        Vf2[F.ravel()] = Vf[Ff.ravel()]
        Vf = Vf2
    hv, ha = _read_hinges(path / "hinges.csv", len(P))
    return Bundle(path=path, pattern_mm=P[:, :2] * unit, folded_mm=Vf * unit, faces=F, hinge_v=hv,
                  hinge_angle_rad=ha, model_unit_mm=unit, report=report)


def _read_hinges(path, n_vertices) -> tuple[np.ndarray, np.ndarray]:
    from fab.text_files import read_text

    reader = csv.DictReader(io.StringIO(read_text(path, "hinge table"), newline=""))
    missing = {"v0", "v1", "angle_rad"} - set(reader.fieldnames or ())
    if missing:
        raise FabError(f"{path}: header lacks {', '.join(sorted(missing))} (need v0,v1,angle_rad,length)")
    unread = [c for c in reader.fieldnames if c not in HINGE_COLUMNS]
    if unread:
        log.warning("%s: column(s) %s are not read (fab reads %s)", path, ", ".join(repr(c) for c in unread),
                    ", ".join(HINGE_COLUMNS))
    rows = []
    for lineno, row in enumerate(reader, 2):
        try:
            rows.append((int(row["v0"]), int(row["v1"]), float(row["angle_rad"])))
        except (TypeError, ValueError) as exc:
            raise FabError(f"{path}:{lineno}: malformed row {row}") from exc
    hv = np.array([r[:2] for r in rows], dtype=np.int64).reshape(-1, 2)
    ha = np.array([r[2] for r in rows], dtype=np.float64)
    if len(hv) and (hv.min() < 0 or hv.max() >= n_vertices):
        raise FabError(f"{path}: a hinge refers to a vertex that pattern.obj does not have")
    if np.any(np.abs(ha) >= np.pi):
        raise FabError(f"{path}: |angle_rad| must be below pi")
    return hv, ha


def write_bundle(path, pattern, faces, folded, hinge_v, hinge_angle_rad, model_unit_mm=1.0, extra_report=None):
    """Write a minimal bundle (for tests and benchmarks): pattern.obj, folded.obj, hinges.csv, report.json."""
    path = pathlib.Path(path)
    path.mkdir(parents=True, exist_ok=True)
    P = np.zeros((len(pattern), 3))
    P[:, :2] = np.asarray(pattern)[:, :2]
    write_obj(path / "pattern.obj", P, faces)
    write_obj(path / "folded.obj", folded, faces)
    with open(path / "hinges.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["v0", "v1", "angle_rad", "length"])
        for (a, b), t in zip(np.asarray(hinge_v), np.asarray(hinge_angle_rad)):
            w.writerow([int(a), int(b), repr(float(t)), repr(float(np.linalg.norm(P[a] - P[b])))])
    report = {"units": {"model_unit_mm": float(model_unit_mm)}, "vertex_source": list(range(len(P)))}
    report.update(extra_report or {})
    (path / "report.json").write_text(json.dumps(report, indent=1))
