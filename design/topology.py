"""Edge and boundary structure of a triangle mesh, computed once with array operations.

Face ``k``'s edge ``j`` runs from ``F[k, j]`` to ``F[k, (j + 1) % 3]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class Topology:
    """Edges and boundary of a mesh.

    Attributes
    ----------
    E : (k, 2) int64, unique undirected edges, ``E[:, 0] < E[:, 1]``
    FE : (m, 3) int64, index into E of face k's edge j
    EF : (k, 2) int64, the faces on each edge (``EF[:, 1] == -1`` on the boundary)
    EF_side : (k, 2) int64, which edge slot j of each face in EF holds the edge (-1 where no face)
    boundary_edge : (k,) bool
    boundary_vertex : (n,) bool
    """

    E: np.ndarray
    FE: np.ndarray
    EF: np.ndarray
    EF_side: np.ndarray
    boundary_edge: np.ndarray
    boundary_vertex: np.ndarray
    max_faces_per_edge: int
    n_vertices: int


def half_edges(F: np.ndarray) -> np.ndarray:
    """(3m, 2) directed edges, face k's edge j at row 3k + j."""
    return np.stack([F, np.roll(F, -1, axis=1)], axis=2).reshape(-1, 2)


def topology(F: np.ndarray, n_vertices: int) -> Topology:
    """Build the edge structure of ``F``. Works on non-manifold input (see ``max_faces_per_edge``)."""
    F = np.asarray(F, dtype=np.int64)
    H = half_edges(F)
    key = np.sort(H, axis=1)
    E, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    FE = inv.reshape(-1, 3)
    k = len(E)
    order = np.argsort(inv, kind="stable")
    start = np.zeros(k + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    EF = -np.ones((k, 2), dtype=np.int64)
    EF_side = -np.ones((k, 2), dtype=np.int64)
    first = order[start[:-1]]
    EF[:, 0], EF_side[:, 0] = first // 3, first % 3
    two = counts >= 2
    second = order[start[:-1][two] + 1]
    EF[two, 1], EF_side[two, 1] = second // 3, second % 3
    boundary_edge = counts == 1
    boundary_vertex = np.zeros(n_vertices, dtype=bool)
    boundary_vertex[E[boundary_edge].ravel()] = True
    return Topology(E=E, FE=FE, EF=EF, EF_side=EF_side, boundary_edge=boundary_edge,
                    boundary_vertex=boundary_vertex, max_faces_per_edge=int(counts.max()) if k else 0,
                    n_vertices=n_vertices)


def edge_runs(F: np.ndarray, topo: Topology) -> np.ndarray:
    """(k, 2) int64: each edge of ``topo`` as it runs in its first face ``EF[:, 0]`` (from ``F[f, j]`` to
    ``F[f, (j + 1) % 3]``), the direction the fold-angle sign and a boundary's direction are taken along."""
    F = np.asarray(F, dtype=np.int64)
    f, j = topo.EF[:, 0], topo.EF_side[:, 0]
    return np.stack([F[f, j], F[f, (j + 1) % 3]], axis=1)


def edge_index(topo: Topology, pairs: np.ndarray) -> np.ndarray:
    """(p,) int64: the index into ``topo.E`` of each vertex pair (p, 2), in either order; -1 where the two
    vertices share no edge."""
    pairs = np.sort(np.asarray(pairs, dtype=np.int64).reshape(-1, 2), axis=1)
    if not len(topo.E):
        return np.full(len(pairs), -1, dtype=np.int64)
    n = int(max(topo.E.max(), pairs.max(initial=0))) + 1
    ekey = topo.E[:, 0] * n + topo.E[:, 1]  # increasing: E is sorted by (E[:, 0], E[:, 1])
    key = pairs[:, 0] * n + pairs[:, 1]
    pos = np.clip(np.searchsorted(ekey, key), 0, len(ekey) - 1)
    return np.where(ekey[pos] == key, pos, -1)


def boundary_loops(F: np.ndarray, n_vertices: int) -> list[np.ndarray]:
    """Boundary loops as vertex sequences, in the direction the faces traverse them.

    Each loop starts at the tail of the first boundary half-edge (face order) that no earlier loop took. A vertex
    where the boundary touches itself (two boundary edges leave it) is passed through: the walk takes the first
    unused edge leaving it, and appears in the loop once per visit.
    """
    H = half_edges(np.asarray(F, dtype=np.int64))
    key = np.sort(H, axis=1)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    bh = H[counts[inv.ravel()] == 1]
    # the boundary half-edges leaving each vertex, in face order: order[start[v]:end[v]]; they are taken in that
    # order (a loop starts at the first half-edge not taken), so next_free[v] is the first not taken yet
    tail, head = bh[:, 0].tolist(), bh[:, 1].tolist()
    order = np.argsort(bh[:, 0], kind="stable").tolist()
    bounds = np.searchsorted(bh[np.asarray(order, dtype=np.int64), 0] if len(bh) else bh[:, 0],
                             np.arange(n_vertices + 1)).tolist()
    next_free, used = bounds[:-1], [False] * len(bh)
    loops = []
    for h0 in range(len(bh)):
        if used[h0]:
            continue
        s = tail[h0]
        loop, h = [s], h0
        while True:
            used[h] = True
            next_free[tail[h]] += 1
            v = head[h]
            if v == s or next_free[v] >= bounds[v + 1]:
                break
            loop.append(v)
            h = order[next_free[v]]
        loops.append(np.array(loop, dtype=np.int64))
    return loops


def face_components(F: np.ndarray, n_vertices: int) -> tuple[int, np.ndarray]:
    """Connected components of faces that share an edge: (count, label per face)."""
    topo = topology(F, n_vertices)
    inner = topo.EF[:, 1] >= 0
    a, b = topo.EF[inner, 0], topo.EF[inner, 1]
    m = len(F)
    A = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(m, m))
    return sp.csgraph.connected_components(A, directed=False)


def corner_fans(F: np.ndarray, n_vertices: int, join: np.ndarray | None = None) -> np.ndarray:
    """Label each corner (face k's corner j at index 3k + j) by the edge-connected fan of faces around its vertex.

    Two corners of one vertex share a label when their faces are joined across edges at that vertex (a manifold
    vertex has one fan, a vertex where faces meet only at a point has several). ``join``, (p, 2) corner indices,
    puts further pairs of corners under one label. Returns (3m,) int labels.
    """
    F = np.asarray(F, dtype=np.int64)
    m = len(F)
    topo = topology(F, n_vertices)
    corner = lambda f, v: 3 * f + np.argmax(F[f] == v[:, None], axis=1)  # noqa: E731
    inner = np.flatnonzero(topo.EF[:, 1] >= 0)
    f1, f2 = topo.EF[inner, 0], topo.EF[inner, 1]
    rows, cols = [], []
    for end in (0, 1):
        v = topo.E[inner, end]
        rows.append(corner(f1, v))
        cols.append(corner(f2, v))
    if join is not None and len(join):
        rows.append(np.asarray(join)[:, 0])
        cols.append(np.asarray(join)[:, 1])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    A = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * m, 3 * m))
    return sp.csgraph.connected_components(A, directed=False)[1]


def vertex_fans(F: np.ndarray, n_vertices: int) -> np.ndarray:
    """Number of edge-connected fans of faces around each vertex (1 on a manifold; 0 if unreferenced)."""
    F = np.asarray(F, dtype=np.int64)
    label = corner_fans(F, n_vertices)
    pairs = np.unique(np.column_stack([F.ravel(), label]), axis=0)
    return np.bincount(pairs[:, 0], minlength=n_vertices)
