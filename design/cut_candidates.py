"""Where to cut and along which edges (paper sections 4.1 and 4.2).

The paper's vertex rule (theta(v) against 2 pi +- xi) was made on meshes of tens to hundreds of triangles. On a
mesh of 10^4 triangles the angle defect of a single vertex is tiny (a hemisphere's 2 pi spread over thousands of
vertices), so no vertex would ever leave the xi band. Here the defect is integrated over a disk of radius
``radius`` (a fixed fraction of the bounding-box diagonal) around each vertex: the same number on a coarse and a
fine mesh of the same shape, and on the paper's coarse models it is close to the single-vertex defect. The paper's
interior cut (two incident edges at an angle above pi/2 at the vertex, neither touching the boundary) is kept and
each edge is extended as straight as the mesh allows to a slit of a length comparable with that disk, for the same
reason: two edges of a fine mesh release nothing. The boundary cut is the paper's: the shortest path from the
vertex to the boundary, by one multi-source Dijkstra from all boundary vertices (scipy.sparse.csgraph).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph
from scipy.spatial import cKDTree

from design.angle_sums import angle_sums


def integrated_defect(V: np.ndarray, F: np.ndarray, interior: np.ndarray, radius: float,
                      tree: cKDTree | None = None, max_centres: int = 3000) -> np.ndarray:
    """(n,) 2 pi + the sum of (theta(u) - 2 pi) over the interior vertices u within ``radius`` of each vertex.

    V are the input positions of the (cut) mesh's vertices; boundary vertices (cut sides included) add nothing.
    On a large mesh the sum is evaluated at ``max_centres`` evenly spread interior vertices only (NaN elsewhere):
    a disk holds thousands of vertices there, and cut centres are far apart anyway.
    """
    theta = angle_sums(V, F)
    d = np.where(interior, theta - 2 * np.pi, 0.0)
    tree = tree or cKDTree(V)
    centres = np.flatnonzero(interior)
    if len(centres) > max_centres:
        centres = centres[np.linspace(0, len(centres) - 1, max_centres).astype(np.int64)]
    out = np.full(len(V), np.nan)
    if not len(centres):
        return out
    balls = tree.query_ball_point(V[centres], radius, return_sorted=False)
    counts = np.array([len(b) for b in balls])
    idx = np.concatenate([np.asarray(b, dtype=np.int64) for b in balls])
    out[centres] = 2 * np.pi + np.add.reduceat(d[idx], np.r_[0, np.cumsum(counts)[:-1]])
    return out


def neighbours(E: np.ndarray, n: int) -> sp.csr_matrix:
    """Vertex adjacency (n, n) of the edge list E (k, 2)."""
    A = sp.coo_matrix((np.ones(2 * len(E)), (np.concatenate([E[:, 0], E[:, 1]]),
                                              np.concatenate([E[:, 1], E[:, 0]]))), shape=(n, n))
    return A.tocsr()


def _ray(V, adj, start, first, allowed, used, half_length, max_edges=12):
    """Extend the edge start->first as straight as the mesh allows until it is ``half_length`` long (or has
    ``max_edges`` edges: on a fine mesh the length cap alone would make slits of dozens of edges, and long cuts
    leave artifacts on the folded part)."""
    path = [start, first]
    length = float(np.linalg.norm(V[first] - V[start]))
    direction = (V[first] - V[start]) / max(length, 1e-300)
    while length < half_length and len(path) <= max_edges:
        w = path[-1]
        nb = adj.indices[adj.indptr[w]:adj.indptr[w + 1]]
        nb = nb[allowed[nb] & ~used[nb]]
        if not len(nb):
            break
        d = V[nb] - V[w]
        ln = np.linalg.norm(d, axis=1)
        cos = (d @ direction) / np.maximum(ln, 1e-300)
        k = int(np.argmax(cos))
        if cos[k] < 0.7:  # more than 45 degrees off: the slit would bend, stop here
            break
        # the next vertex must not touch the slit built so far (a slit that touches itself encloses faces)
        x = nb[k]
        xn = adj.indices[adj.indptr[x]:adj.indptr[x + 1]]
        if used[xn].sum() > 1:
            break
        path.append(x)
        used[x] = True
        length += ln[k]
        direction = d[k] / max(ln[k], 1e-300)
    return path, length


def interior_cut(v: int, V: np.ndarray, adj: sp.csr_matrix, allowed: np.ndarray, half_length: float,
                 min_angle_rad: float = np.pi / 2):
    """The interior cut through vertex v as a vertex polyline [a, ..., v, ..., b], or None.

    Paper 4.1: incident edges with an endpoint on the boundary (here: any vertex not ``allowed``: boundary,
    forbidden) are dropped; of the pairs at an angle above pi/2 at v, the straightest (largest angle) wins, then
    the shortest. Each edge is extended to about ``half_length`` (at least the edge itself).
    """
    nb = adj.indices[adj.indptr[v]:adj.indptr[v + 1]]
    nb = nb[allowed[nb]]
    if len(nb) < 2 or not allowed[v]:
        return None
    d = V[nb] - V[v]
    d /= np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
    cosang = np.clip(d @ d.T, -1, 1)
    best = None
    for i in range(len(nb)):
        for j in range(i + 1, len(nb)):
            ang = float(np.arccos(cosang[i, j]))
            if ang <= min_angle_rad:
                continue
            used = np.zeros(len(V), dtype=bool)
            used[[v, nb[i], nb[j]]] = True
            ri, li = _ray(V, adj, v, nb[i], allowed, used, half_length)
            rj, lj = _ray(V, adj, v, nb[j], allowed, used, half_length)
            key = (-round(ang, 2), li + lj)
            if best is None or key < best[0]:
                best = (key, ri[::-1] + rj[1:])
    return None if best is None else np.array(best[1], dtype=np.int64)


def boundary_paths(V: np.ndarray, E: np.ndarray, boundary_edge: np.ndarray, boundary_vertex: np.ndarray,
                   sources: np.ndarray, allowed: np.ndarray, vertex_weight: np.ndarray | None = None):
    """Shortest paths from every vertex to the nearest of ``sources``, by one multi-source Dijkstra (paper 4.2).

    Edges on the boundary, edges joining two boundary vertices (opening one would cut a piece off) and edges
    touching a vertex that is not ``allowed`` are left out; an edge's weight is its length times the mean
    ``vertex_weight`` of its ends (the designer's edge weights, paper 4.4). Returns (distance (n,), predecessor
    (n,)); follow it with :func:`path_to_source`.
    """
    n = len(V)
    w = np.ones(n) if vertex_weight is None else vertex_weight
    keep = (~boundary_edge & ~(boundary_vertex[E[:, 0]] & boundary_vertex[E[:, 1]])
            & (allowed | np.isin(np.arange(n), sources))[E[:, 0]] & (allowed | np.isin(np.arange(n), sources))[E[:, 1]])
    Ek = E[keep]
    length = np.linalg.norm(V[Ek[:, 0]] - V[Ek[:, 1]], axis=1) * 0.5 * (w[Ek[:, 0]] + w[Ek[:, 1]])
    G = sp.csr_matrix((np.maximum(length, 1e-300), (Ek[:, 0], Ek[:, 1])), shape=(n, n))
    if not len(sources):
        return np.full(n, np.inf), np.full(n, -9999)
    dist, pred = csgraph.dijkstra(G, directed=False, indices=sources, min_only=True, return_predecessors=True)[:2]
    return dist, pred


def path_to_source(v: int, pred: np.ndarray) -> np.ndarray | None:
    """The polyline [source, ..., v] from a Dijkstra predecessor array, or None when v is unreachable."""
    path = [v]
    while pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
        if len(path) > len(pred):
            return None
    return np.array(path[::-1], dtype=np.int64) if len(path) > 1 else None


def pick_separated(score: np.ndarray, eligible: np.ndarray, V: np.ndarray, separation: float, k: int) -> list[int]:
    """Up to k eligible vertices by decreasing score, no two closer than ``separation`` (model units)."""
    order = np.flatnonzero(eligible)
    order = order[np.argsort(-score[order], kind="stable")]
    chosen: list[int] = []
    for v in order:
        if len(chosen) >= k:
            break
        if chosen and np.min(np.linalg.norm(V[chosen] - V[v], axis=1)) < separation:
            continue
        chosen.append(int(v))
    return chosen
