"""Exact planar layout of an intrinsically flat mesh: the pattern whose triangles are the 3D triangles.

Each face's rotation in the plane is propagated over a spanning tree of the dual graph (pointer jumping, so it is
vectorized: log2(depth) passes), then positions come from one global solve with those rotations (the flattening's
prefactored Laplacian). When every interior angle sum is 2 pi the result is exact up to round-off; a few elastic
flattening iterations then clean the round-off.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from design.flatten import Flattener
from design.topology import topology


def _rot(phi: np.ndarray) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([np.stack([c, -s], axis=1), np.stack([s, c], axis=1)], axis=1)


def face_rotations(flat: Flattener) -> np.ndarray:
    """(m,) in-plane rotation angle of each face's local frame, consistent across a spanning tree."""
    F, Q = flat.Fp, flat.Q  # faces over the pattern's vertices (glued ones shared: design.flatten)
    m = len(F)
    topo = topology(F, flat.n_pattern)
    inner = np.flatnonzero(topo.EF[:, 1] >= 0)
    f1, f2 = topo.EF[inner, 0], topo.EF[inner, 1]
    adj = sp.csr_matrix((np.concatenate([inner, inner]) + 1, (np.concatenate([f1, f2]), np.concatenate([f2, f1]))),
                        shape=(m, m))
    order, pred = csgraph.breadth_first_order(adj, 0, directed=False, return_predecessors=True)
    if len(order) != m:
        raise ValueError("layout needs an edge-connected mesh")
    child = order[1:]
    parent = pred[child]
    edge = np.asarray(adj[child, parent]).ravel().astype(np.int64) - 1
    a, b = topo.E[edge, 0], topo.E[edge, 1]

    def direction(faces):
        sa = np.argmax(F[faces] == a[:, None], axis=1)
        sb = np.argmax(F[faces] == b[:, None], axis=1)
        d = Q[faces, sb] - Q[faces, sa]
        return np.arctan2(d[:, 1], d[:, 0])

    delta = np.zeros(m)
    delta[child] = direction(parent) - direction(child)
    up = np.full(m, -1, dtype=np.int64)
    up[child] = parent
    acc = delta.copy()
    # pointer jumping: acc[f] becomes the sum of delta along the path from f to the root
    while (up >= 0).any():
        has = up >= 0
        acc[has] += acc[up[has]]
        nxt = np.full(m, -1, dtype=np.int64)
        nxt[has] = up[up[has]]
        up = nxt
    return acc


def layout(V: np.ndarray, F: np.ndarray, polish_iterations: int = 3, flattener: Flattener | None = None
           ) -> np.ndarray:
    """(n, 2) planar layout of the 3D mesh (V, F), exact for an intrinsically flat, edge-connected mesh."""
    flat = flattener or Flattener(V, F)
    R = _rot(face_rotations(flat))
    P = flat.global_step(R, np.zeros(2))
    if polish_iterations:
        P, _ = flat.run(P, iterations=polish_iterations, rel_tol=0.0)
    return P


def align_2d(P: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """P rotated and translated (no reflection, no scaling) to best match ref in least squares."""
    pc, rc = P.mean(0), ref.mean(0)
    H = (P - pc).T @ (ref - rc)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1.0, d]) @ U.T
    return (P - pc) @ R.T + rc
