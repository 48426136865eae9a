"""Opening edges of a triangle mesh (paper section 4): the topological half of cut insertion.

A cut is a set of interior edges to open. Every vertex is rebuilt from its corners: two corners of the same vertex
in faces that share an edge stay one vertex unless that edge is cut. The connected groups of corners become the new
vertices, so a vertex on a cut path splits into one copy per side and the surface stays a two-manifold with
boundary (each new vertex has exactly one fan of faces). The first copy of a vertex keeps its id; further copies
are appended, and ``parent`` maps every new vertex to the vertex it was copied from, so positions carry over
(a warm start) and ``vertex_source`` stays the map to the input.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from design.errors import DesignError
from design.topology import boundary_loops, face_components, topology


@dataclass(frozen=True)
class CutMesh:
    """A mesh after cutting.

    Attributes
    ----------
    F : (m, 3) int64, the faces (same order as before), on the new vertex ids
    parent : (n_new,) int64, the vertex each new vertex was copied from (identity on the old ids)
    """

    F: np.ndarray
    parent: np.ndarray

    @property
    def n_vertices(self) -> int:
        return len(self.parent)


def open_edges(F: np.ndarray, n_vertices: int, edges) -> CutMesh:
    """Open ``edges`` ((k, 2) vertex pairs, each an interior edge of F) and split the vertices along them.

    Raises
    ------
    DesignError
        If an edge is not an edge of the mesh or already on the boundary, or if the cut would split the surface
        into pieces.
    """
    F = np.asarray(F, dtype=np.int64)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    m = len(F)
    topo = topology(F, n_vertices)
    eid = edge_ids(topo, edges)
    if (eid < 0).any():
        bad = edges[np.flatnonzero(eid < 0)[0]]
        raise DesignError(f"cut edge ({bad[0]}, {bad[1]}) is not an edge of the mesh")
    if topo.boundary_edge[eid].any():
        bad = edges[np.flatnonzero(topo.boundary_edge[eid])[0]]
        raise DesignError(f"cut edge ({bad[0]}, {bad[1]}) is already on the boundary")
    cut = np.zeros(len(topo.E), dtype=bool)
    cut[eid] = True
    inner = np.flatnonzero((topo.EF[:, 1] >= 0) & ~cut)
    f1, f2 = topo.EF[inner, 0], topo.EF[inner, 1]
    rows, cols = [], []
    for end in (0, 1):
        v = topo.E[inner, end]
        rows.append(3 * f1 + np.argmax(F[f1] == v[:, None], axis=1))
        cols.append(3 * f2 + np.argmax(F[f2] == v[:, None], axis=1))
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    A = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * m, 3 * m))
    _, label = sp.csgraph.connected_components(A, directed=False)
    vert = F.ravel()
    # one new vertex per (old vertex, corner group); the group met first for each old vertex keeps the old id
    groups, first, inv = np.unique(label, return_index=True, return_inverse=True)
    g_vertex = vert[first]
    order = np.lexsort((first, g_vertex))
    new_id = np.empty(len(groups), dtype=np.int64)
    is_first = np.ones(len(order), dtype=bool)
    is_first[1:] = g_vertex[order][1:] != g_vertex[order][:-1]
    new_id[order[is_first]] = g_vertex[order[is_first]]
    extra = order[~is_first]
    new_id[extra] = n_vertices + np.arange(len(extra))
    parent = np.concatenate([np.arange(n_vertices), g_vertex[extra]])
    Fn = new_id[inv.ravel()].reshape(-1, 3)
    if face_components(Fn, len(parent))[0] != face_components(F, n_vertices)[0]:
        raise DesignError("the cut would split the surface into separate pieces")
    return CutMesh(F=Fn, parent=parent)


def edge_ids(topo, edges: np.ndarray) -> np.ndarray:
    """Index into topo.E of each (a, b) pair, -1 where the pair is not an edge."""
    edges = np.sort(np.asarray(edges, dtype=np.int64).reshape(-1, 2), axis=1)
    if not len(edges):
        return np.zeros(0, dtype=np.int64)
    n = int(max(topo.n_vertices, edges.max() + 1))
    key = topo.E[:, 0] * n + topo.E[:, 1]
    q = edges[:, 0] * n + edges[:, 1]
    order = np.argsort(key)
    pos = np.searchsorted(key[order], q)
    pos = np.minimum(pos, len(key) - 1)
    hit = key[order][pos] == q
    return np.where(hit, order[pos], -1)


def path_edges(path) -> np.ndarray:
    """(k - 1, 2) consecutive vertex pairs of a polyline of vertex ids."""
    path = np.asarray(path, dtype=np.int64)
    return np.column_stack([path[:-1], path[1:]])


def hole_loops(F: np.ndarray, n_vertices: int, outer: np.ndarray) -> list[np.ndarray]:
    """The boundary loops with no vertex in ``outer`` (n,) bool, the original boundary: the interior-cut holes."""
    return [loop for loop in boundary_loops(F, n_vertices) if len(loop) >= 3 and not outer[loop].any()]
