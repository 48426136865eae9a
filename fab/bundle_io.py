"""Read a design bundle (docs/bundle-format.md) as fabrication sees it: in millimetres, refused in one line.

The files' text is read with fab's checks (fab.text_files) and parsed by design's readers of its own format
(design.obj, design.bundle); the pattern is returned in millimetres (``report.json`` ``units.model_unit_mm``),
faces in file order.
"""

from __future__ import annotations

import logging
import math
import pathlib
from dataclasses import dataclass

import numpy as np

from design.errors import DesignError
from design.topology import Topology, edge_index, topology
from fab.errors import FabError

log = logging.getLogger(__name__)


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


def obj_arrays(path, what: str = "mesh") -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) and triangles (m, 3) of the OBJ file ``path``, vertex order kept: its text read with fab's
    checks (:func:`fab.text_files.read_text`), parsed by :func:`design.obj.parse_obj`.

    Raises
    ------
    FabError
        If the file is missing, not text, or malformed.
    """
    from design.obj import parse_obj
    from fab.text_files import read_text

    try:
        return parse_obj(read_text(path, what), where=path)
    except DesignError as exc:
        raise FabError(str(exc)) from None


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
    P, F = obj_arrays(path / "pattern.obj")
    Vf, Ff = obj_arrays(path / "folded.obj")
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
    from design.bundle import HINGE_COLUMNS, parse_hinges
    from fab.text_files import read_text

    try:
        table = parse_hinges(read_text(path, "hinge table"), path, n_vertices)
    except DesignError as exc:
        raise FabError(str(exc)) from None
    if table.unread_columns:
        log.warning("%s: column(s) %s are not read (fab reads %s)", path,
                    ", ".join(repr(c) for c in table.unread_columns), ", ".join(HINGE_COLUMNS))
    return table.hinge_v, table.angle_rad


def pattern_topology(bundle: Bundle) -> Topology:
    """The edges of the bundle's pattern (:func:`design.topology.topology`).

    Raises
    ------
    FabError
        If an edge is shared by more than two faces (non-manifold pattern).
    """
    topo = topology(bundle.faces, len(bundle.pattern_mm))
    if topo.max_faces_per_edge > 2:
        raise FabError("the pattern is non-manifold: an edge is shared by more than two faces")
    return topo


def hinge_edge_ids(bundle: Bundle, topo: Topology) -> np.ndarray:
    """(k,) int64: the edge of ``topo`` that each row of hinges.csv is.

    Raises
    ------
    FabError
        If a hinge is not an interior edge of the pattern, or is listed twice.
    """
    ids = edge_index(topo, bundle.hinge_v)
    bad = (ids < 0) | topo.boundary_edge[np.maximum(ids, 0)]
    source = bundle.path / "hinges.csv"
    if np.any(bad):
        i = int(np.argmax(bad))
        hv = bundle.hinge_v
        raise FabError(f"{source}: hinge {i} ({hv[i, 0]}, {hv[i, 1]}) is not an interior edge of pattern.obj")
    if len(np.unique(ids)) != len(ids):
        raise FabError(f"{source}: a hinge is listed twice")
    return ids
