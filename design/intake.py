"""Mesh intake: read STL, OBJ, PLY or OFF through trimesh, keep vertex order, clean, and refuse what cannot be
designed (closed, non-manifold, several pieces, non-finite) with a message that names the problem."""

from __future__ import annotations

import codecs
import io
import logging
import pathlib
from dataclasses import dataclass

import numpy as np

from design.errors import DesignError
from design.mesh import Mesh
from design.topology import boundary_loops, corner_fans, face_components, topology, vertex_fans

log = logging.getLogger(__name__)

FORMATS = (".stl", ".obj", ".ply", ".off")


@dataclass(frozen=True)
class IntakeReport:
    """What intake changed: counts of merged vertices, dropped faces and unreferenced vertices removed, and of the
    coincident vertices kept apart (merging them would have joined faces only at a point)."""

    merged_vertices: int
    dropped_degenerate_faces: int
    removed_unreferenced_vertices: int
    boundary_loops: int
    kept_apart_vertices: int = 0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def _polygon_faces(path: pathlib.Path) -> int:
    """Faces with more than three corners in an OBJ or OFF text file (trimesh would triangulate them silently)."""
    suffix = path.suffix.lower()
    n = 0
    try:
        with open(path, "r", errors="replace") as fh:
            if suffix == ".obj":
                for line in fh:
                    if line.startswith("f ") and len(line.split()) > 4:
                        n += 1
            elif suffix == ".off":
                lines = [ln for ln in (s.split("#")[0].strip() for s in fh) if ln]
                if not lines:
                    return 0
                head = lines[0].split()
                counts = (head[1:] if head[0].upper().endswith("OFF") and len(head) > 1 else lines[1].split())
                start = 1 if len(head) > 1 else 2
                nv, nf = int(counts[0]), int(counts[1])
                for ln in lines[start + nv:start + nv + nf]:
                    if int(ln.split()[0]) > 3:
                        n += 1
    except (OSError, ValueError, IndexError):
        return 0
    return n


def _check_text_format(path: pathlib.Path) -> None:
    """OBJ and OFF are text formats: refuse a binary file up front instead of letting a parser guess."""
    if path.suffix.lower() not in (".obj", ".off"):
        return
    head = path.read_bytes()[:4096]
    if any(ch < 9 or 13 < ch < 32 for ch in head):  # control characters never appear in a text mesh
        kind = " (an Apple binary property list)" if head.startswith(b"bplist") else ""
        raise DesignError(f"{path}: not an {path.suffix[1:].upper()} text file{kind}; "
                          f"export the mesh again as {path.suffix[1:].upper()}")


def read_mesh_arrays(path) -> tuple[np.ndarray, np.ndarray]:
    """Read vertices and faces without any processing (vertex order as in the file)."""
    import trimesh

    path = pathlib.Path(path)
    if path.suffix.lower() not in FORMATS:
        raise DesignError(f"{path}: unsupported format {path.suffix!r}; expected one of {', '.join(FORMATS)}")
    if not path.exists():
        raise DesignError(f"{path}: no such file")
    if not path.is_file():
        raise DesignError(f"{path}: is a {'directory' if path.is_dir() else 'special file'}, expected a mesh file")
    if path.stat().st_size == 0:
        raise DesignError(f"{path}: the file is empty")
    try:
        _check_text_format(path)
    except OSError as exc:
        raise DesignError(f"{path}: cannot read the mesh ({exc.strerror})") from None
    polys = _polygon_faces(path)
    if polys:
        raise DesignError(f"{path}: {polys} faces are not triangles; triangulate the mesh first")
    try:
        with open(path, "rb") as fh:
            bom = fh.read(len(codecs.BOM_UTF8)) == codecs.BOM_UTF8
        if bom:  # a text mesh saved by Notepad: trimesh would read the mark as part of the first line
            data = io.BytesIO(path.read_bytes()[len(codecs.BOM_UTF8):])
            loaded = trimesh.load(data, file_type=path.suffix.lower()[1:], process=False, force="mesh")
        else:
            loaded = trimesh.load(str(path), process=False, force="mesh")
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise DesignError(f"{path}: cannot read the mesh ({type(exc).__name__}: {exc})") from None
    V = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=np.float64)
    F = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(V) == 0 or len(F) == 0:
        raise DesignError(f"{path}: the mesh has no triangles")
    return V, F


# A mesh wider than this many of its median edges has a stray vertex (an exporter's sentinel, a typo): against
# its bounding box every real face looks degenerate, and the solver's float64 arithmetic loses the shape. The
# 202k-face mesh of the benchmarks spans 430 median edges; 10^6 leaves room for any real surface.
MAX_EXTENT_IN_EDGES = 1e6


def _check_extent(V: np.ndarray, F: np.ndarray, source: str) -> None:
    """Refuse a mesh whose bounding-box diagonal exceeds :data:`MAX_EXTENT_IN_EDGES` median edge lengths,
    naming the vertex farthest from the median point."""
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    lengths = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)
    lengths = lengths[lengths > 0]
    if not len(lengths):
        return
    edge = float(np.median(lengths))
    extent = float(np.linalg.norm(V.max(0) - V.min(0)))
    if extent > MAX_EXTENT_IN_EDGES * edge:
        far = int(np.argmax(np.linalg.norm(V - np.median(V, axis=0), axis=1)))
        raise DesignError(f"{source}: vertex {far} at ({', '.join(f'{x:.6g}' for x in V[far])}) makes the mesh "
                          f"{extent:.3g} wide, {extent / edge:.2g} times its median edge ({edge:.3g}); "
                          f"a stray vertex? remove it or fix its coordinates")


def clean(V: np.ndarray, F: np.ndarray, source: str = "mesh") -> tuple[Mesh, IntakeReport]:
    """Merge exactly coincident vertices, drop degenerate faces and unreferenced vertices (first-occurrence order
    is kept), then check that the result is one connected, consistently oriented two-manifold with boundary.

    Coincident vertices are merged only where the merged vertex stays manifold: where a surface's boundary touches
    itself at a point (two fans of faces that share no edge there), the vertices stay apart and the mesh is
    accepted; a vertex that the file itself gives to two such fans is refused.

    Raises
    ------
    DesignError
        Naming ``source`` and what is wrong.
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise DesignError(f"{source}: vertices must be 3D points, got shape {V.shape}")
    bad = ~np.isfinite(V).all(axis=1)
    if bad.any():
        raise DesignError(f"{source}: {int(bad.sum())} vertices have non-finite coordinates (NaN or inf), "
                          f"first at vertex {int(np.flatnonzero(bad)[0])}")
    if F.min() < 0 or F.max() >= len(V):
        raise DesignError(f"{source}: a face refers to a vertex that does not exist")
    _check_extent(V, F, source)
    # merge exact duplicates (an STL's triangle soup), keeping the first occurrence's position in the order
    _, first, inv = np.unique(V, axis=0, return_index=True, return_inverse=True)
    Fg = first[inv.ravel()][F]  # every corner on the first occurrence of its position
    a, b, c = V[Fg[:, 0]], V[Fg[:, 1]], V[Fg[:, 2]]
    area2 = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    scale = float(np.linalg.norm(V.max(0) - V.min(0))) or 1.0
    degenerate = (Fg[:, 0] == Fg[:, 1]) | (Fg[:, 1] == Fg[:, 2]) | (Fg[:, 2] == Fg[:, 0]) | (area2 <= 1e-14 * scale**2)
    F, Fg = F[~degenerate], Fg[~degenerate]
    if len(F) == 0:
        raise DesignError(f"{source}: every face is degenerate")
    if len(F) < 2:
        raise DesignError(f"{source}: one triangle has no hinge to fold; a design needs at least two faces "
                          f"that share an edge")
    referenced = len(np.unique(F))  # the given vertices the faces use
    F, apart = _merge_keeping_manifold(F, Fg, len(V))
    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True
    keep = np.flatnonzero(used)
    remap = -np.ones(len(V), dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    merged, removed = referenced - len(keep), len(V) - referenced
    V, F = V[keep], remap[F]
    n = len(V)

    topo = topology(F, n)
    if topo.max_faces_per_edge > 2:
        nm = np.flatnonzero(np.bincount(topo.FE.ravel(), minlength=len(topo.E)) > 2)
        e = topo.E[nm[0]]
        raise DesignError(f"{source}: {len(nm)} non-manifold edges (more than two faces on one edge), first between "
                          f"vertices {int(e[0])} and {int(e[1])}")
    fans = vertex_fans(F, n)
    if (fans > 1).any():
        v = int(np.flatnonzero(fans > 1)[0])
        raise DesignError(f"{source}: {int((fans > 1).sum())} non-manifold vertices (faces meet only at a point), "
                          f"first vertex {v}")
    ncomp, _ = face_components(F, n)
    if ncomp > 1:
        raise DesignError(f"{source}: the mesh has {ncomp} separate components; keep one connected surface")
    # consistent orientation: each interior edge is traversed once in each direction
    inner = topo.EF[:, 1] >= 0
    f1, s1 = topo.EF[inner, 0], topo.EF_side[inner, 0]
    f2, s2 = topo.EF[inner, 1], topo.EF_side[inner, 1]
    same = F[f1, s1] == F[f2, s2]
    if same.any():
        raise DesignError(f"{source}: inconsistent face orientation at {int(same.sum())} edges (first between faces "
                          f"{int(f1[same][0])} and {int(f2[same][0])}); re-orient the faces consistently")
    loops = boundary_loops(F, n)
    if not loops:
        raise DesignError(f"{source}: the surface is closed (no boundary); a flat sheet can only fold into an open "
                          f"surface: cut it open first, e.g. remove the faces of one side or cut along a loop")
    report = IntakeReport(merged, int(degenerate.sum()), removed, len(loops), apart)
    return Mesh(V, F), report


def _merge_keeping_manifold(F: np.ndarray, Fg: np.ndarray, n: int) -> tuple[np.ndarray, int]:
    """Merge coincident vertices except where the merged vertex would join faces only at a point.

    Parameters
    ----------
    F : (m, 3) int64, the given vertex ids.
    Fg : (m, 3) int64, the same corners with every exact duplicate merged (ids of first occurrences).
    n : number of given vertices.

    Returns
    -------
    (m, 3) int64 vertex ids, each the smallest given id of its merged vertex, and how many more vertices this keeps
    than merging every duplicate would (positions kept apart). Corners of a merged vertex stay together where
    their faces are joined across edges (one fan) or the given mesh already shared the vertex; fans that meet
    only at the merged point (a boundary that touches itself) keep a vertex each. A given vertex that is
    already non-manifold stays as it is, for the checks that follow to refuse it.
    """
    given = F.ravel()
    order = np.argsort(given, kind="stable")
    same = given[order[1:]] == given[order[:-1]]
    join = np.column_stack([order[:-1][same], order[1:][same]])
    label = corner_fans(Fg, n, join=join)
    rep = np.full(label.max() + 1, np.iinfo(np.int64).max)
    np.minimum.at(rep, label, given)
    out = rep[label].reshape(-1, 3)
    return out, int(len(np.unique(out)) - len(np.unique(Fg)))


def load_mesh(path) -> tuple[Mesh, IntakeReport]:
    """Read and clean a mesh file; see :func:`clean`."""
    V, F = read_mesh_arrays(path)
    mesh, report = clean(V, F, source=str(path))
    if report.merged_vertices or report.dropped_degenerate_faces:
        log.info("%s: merged %d duplicate vertices, dropped %d degenerate faces", path, report.merged_vertices,
                 report.dropped_degenerate_faces)
    if report.kept_apart_vertices:
        log.info("%s: kept %d coincident vertices apart (the surface touches itself there only at a point)", path,
                 report.kept_apart_vertices)
    return mesh, report
