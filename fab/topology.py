"""Edges of a triangle mesh: which faces meet at each edge, boundary loops, and the hinge-to-edge map."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fab.errors import FabError


@dataclass(frozen=True)
class EdgeMap:
    """Unique undirected edges of a triangle mesh.

    Attributes
    ----------
    edges : (E, 2) int64, vertex ids as the edge runs in ``faces_of[:, 0]`` (its first face).
    faces_of : (E, 2) int64, the two faces meeting at the edge; -1 in column 1 for a boundary edge.
    face_edges : (m, 3) int64, edge id of face f's edge opposite... no: edge k runs F[f, k] -> F[f, (k+1) % 3].
    """

    edges: np.ndarray
    faces_of: np.ndarray
    face_edges: np.ndarray

    @property
    def interior(self) -> np.ndarray:
        return self.faces_of[:, 1] >= 0


def edge_map(F: np.ndarray) -> EdgeMap:
    """Build the :class:`EdgeMap` of triangles ``F`` (m, 3).

    Raises
    ------
    FabError
        If an edge is shared by more than two faces (non-manifold pattern).
    """
    F = np.asarray(F, dtype=np.int64)
    m = len(F)
    a = F.ravel()
    b = F[:, [1, 2, 0]].ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * (int(F.max()) + 1) + hi
    uniq, inv, counts = np.unique(key, return_inverse=True, return_counts=True)
    if counts.max(initial=0) > 2:
        raise FabError("the pattern is non-manifold: an edge is shared by more than two faces")
    E = len(uniq)
    face_of_half = np.repeat(np.arange(m), 3)
    order = np.argsort(inv, kind="stable")
    first = np.full(E, -1, np.int64)
    second = np.full(E, -1, np.int64)
    inv_sorted = inv[order]
    starts = np.searchsorted(inv_sorted, np.arange(E))
    first_half = order[starts]
    first[:] = face_of_half[first_half]
    two = counts == 2
    second_half = order[starts[two] + 1]
    second[two] = face_of_half[second_half]
    edges = np.stack([a[first_half], b[first_half]], axis=1)
    return EdgeMap(edges=edges, faces_of=np.stack([first, second], axis=1), face_edges=inv.reshape(m, 3))


def hinge_edge_ids(emap: EdgeMap, hinge_v: np.ndarray, source: str = "hinges.csv") -> np.ndarray:
    """The edge id of each hinge row (v0, v1).

    Raises
    ------
    FabError
        If a hinge is not an interior edge of the pattern.
    """
    n = int(max(emap.edges.max(initial=0), np.asarray(hinge_v).max(initial=0))) + 1
    ekey = np.minimum(emap.edges[:, 0], emap.edges[:, 1]) * n + np.maximum(emap.edges[:, 0], emap.edges[:, 1])
    order = np.argsort(ekey)
    hv = np.asarray(hinge_v, dtype=np.int64)
    hkey = np.minimum(hv[:, 0], hv[:, 1]) * n + np.maximum(hv[:, 0], hv[:, 1])
    pos = np.searchsorted(ekey[order], hkey)
    pos = np.clip(pos, 0, len(order) - 1)
    ids = order[pos]
    bad = (ekey[ids] != hkey) | ~emap.interior[ids]
    if np.any(bad):
        i = int(np.argmax(bad))
        raise FabError(f"{source}: hinge {i} ({hv[i, 0]}, {hv[i, 1]}) is not an interior edge of pattern.obj")
    return ids


def boundary_loops(F: np.ndarray, emap: EdgeMap | None = None) -> list[np.ndarray]:
    """Closed loops of boundary edges, each a vertex id array in the faces' (counter-clockwise) direction."""
    emap = emap or edge_map(F)
    bnd = ~emap.interior
    nxt = {}
    for a, b in emap.edges[bnd]:
        nxt.setdefault(int(a), []).append(int(b))
    loops, used = [], set()
    for start in list(nxt):
        for first in nxt[start]:
            if (start, first) in used:
                continue
            loop, u, v = [start], start, first
            while True:
                used.add((u, v))
                if v == start:
                    break
                loop.append(v)
                cand = [w for w in nxt.get(v, []) if (v, w) not in used]
                if not cand:
                    break
                u, v = v, cand[0]
            loops.append(np.array(loop, dtype=np.int64))
    return loops
