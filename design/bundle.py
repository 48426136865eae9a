"""Write and read the design bundle (docs/bundle-format.md): the contract with everything after design."""

from __future__ import annotations

import csv
import json
import pathlib

import numpy as np

from design.atomic import atomic_directory, check_replaceable
from design.render import render_pattern_svg, render_preview_png

# every file of a bundle (docs/bundle-format.md); a folder holding anything else is not one, and is never replaced
BUNDLE_FILES = ("input.obj", "folded.obj", "pattern.obj", "hinges.csv", "report.json", "pattern.svg", "preview.png")
# keys of report.json that every bundle written by write_bundle has (fab.cmd_design.build_report)
_REPORT_KEYS = ("software_version", "units", "vertex_source", "metrics", "parameters")


def write_obj(path, V: np.ndarray, F: np.ndarray, header: str = "") -> None:
    V = np.asarray(V, dtype=np.float64)
    if V.shape[1] == 2:
        V = np.column_stack([V, np.zeros(len(V))])
    with open(path, "w") as fh:
        if header:
            fh.write("".join(f"# {line}\n" for line in header.splitlines()))
        np.savetxt(fh, V, fmt="v %.17g %.17g %.17g")
        np.savetxt(fh, np.asarray(F, dtype=np.int64) + 1, fmt="f %d %d %d")


def read_obj(path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of an OBJ written by :func:`write_obj` (or any triangle OBJ), order kept."""
    V, F = [], []
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                V.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                F.append([int(tok.split("/")[0]) - 1 for tok in line.split()[1:4]])
    return np.array(V, dtype=np.float64).reshape(-1, 3), np.array(F, dtype=np.int64).reshape(-1, 3)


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
    path = pathlib.Path(path)
    try:
        names = {p.name for p in path.iterdir()}
        report = json.loads((path / "report.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    return (isinstance(report, dict) and all(k in report for k in _REPORT_KEYS)
            and names <= set(BUNDLE_FILES))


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
        with open(tmp / "hinges.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["v0", "v1", "angle_rad", "length"])
            for row in zip(h.v0.tolist(), h.v1.tolist(), h.angle_rad.tolist(), h.length.tolist()):
                w.writerow([row[0], row[1], repr(row[2]), repr(row[3])])
        (tmp / "report.json").write_text(json.dumps(_jsonable(report), indent=1))
        render_pattern_svg(tmp / "pattern.svg", design, unit_mm=unit_mm)
        render_preview_png(tmp / "preview.png", design, unit_mm=unit_mm)
    return out_dir

