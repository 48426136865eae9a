"""A pattern folded by given hinge angles: the shape a print makes when each hinge folds by what its width gives.

:func:`fold_by_angles` visits the faces breadth-first over a spanning tree of the hinges: a child face takes its
parent's rigid motion composed with a rotation by ``-angle`` about the shared edge as it runs in the parent (the
sign of docs/bundle-format.md: positive is a valley seen from the front). Hinges off the tree close loops around
interior vertices; where the angles are not those of a real folded surface (a quantized width's angle, a hinge the
printer cannot make), the loops disagree, and :func:`relax_by_angles` finds the least-squares state: every face
rigid, every hinge as near its angle as the loops allow, the faces of one panel (their shared edges not hinges)
held together much more stiffly than a hinge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

from design.rotations import nearest_rotations
from design.topology import Topology, topology


def rodrigues(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices (k, 3, 3) about unit ``axis`` (k, 3) by ``angle`` (k,) radians."""
    x, y, z = axis.T
    c, s = np.cos(angle), np.sin(angle)
    C = 1 - c
    return np.stack([
        np.stack([c + x * x * C, x * y * C - z * s, x * z * C + y * s], -1),
        np.stack([y * x * C + z * s, c + y * y * C, y * z * C - x * s], -1),
        np.stack([z * x * C - y * s, z * y * C + x * s, c + z * z * C], -1),
    ], 1)


@dataclass(frozen=True)
class Refolded:
    """The pattern folded by angles: vertices (n, 3), each face's own copy (m, 3, 3), and the largest distance
    between a vertex and a face's copy of it (0 when the loops close)."""

    vertices: np.ndarray
    face_vertices: np.ndarray
    closure_error_max: float


def _runs(F: np.ndarray, topo: Topology, e: np.ndarray):
    """Vertices (a, b) of edges ``e`` as they run in their first face."""
    f, s = topo.EF[e, 0], topo.EF_side[e, 0]
    return F[f, s], F[f, (s + 1) % 3]


def fold_by_angles(P: np.ndarray, F: np.ndarray, edge_angle: np.ndarray, topo: Topology | None = None) -> Refolded:
    """Fold the flat pattern P (n, 2) with faces F by ``edge_angle`` (one per edge of ``topo``; boundary edges are
    ignored) along a breadth-first spanning tree from a face near each piece's middle."""
    F = np.asarray(F, dtype=np.int64)
    topo = topo or topology(F, len(P))
    m = len(F)
    P3 = np.column_stack([np.asarray(P, dtype=np.float64)[:, :2], np.zeros(len(P))])
    inner = np.flatnonzero(topo.EF[:, 1] >= 0)
    f1, f2 = topo.EF[inner, 0], topo.EF[inner, 1]
    G = sp.coo_matrix((np.ones(2 * len(inner)), (np.r_[f1, f2], np.r_[f2, f1])), shape=(m, m)).tocsr()
    ncomp, labels = connected_components(G, directed=False)
    pair = {}
    for k, e in enumerate(inner):
        pair[(int(f1[k]), int(f2[k]))] = e
        pair[(int(f2[k]), int(f1[k]))] = e
    R = np.zeros((m, 3, 3))
    t = np.zeros((m, 3))
    for c in range(ncomp):
        members = np.flatnonzero(labels == c)
        cen = P3[F[members]].mean(1)
        root = int(members[np.argmin(np.linalg.norm(cen - cen.mean(0), axis=1))])
        order, pred = breadth_first_order(G, root, directed=False, return_predecessors=True)
        depth = {root: 0}
        R[root] = np.eye(3)
        for f in order[1:]:
            depth[int(f)] = depth[int(pred[f])] + 1
        levels = {}
        for f in order[1:]:
            levels.setdefault(depth[int(f)], []).append(int(f))
        for dlev in sorted(levels):
            fs = np.array(levels[dlev])
            ps = pred[fs]
            es = np.array([pair[(int(p), int(f))] for p, f in zip(ps, fs)])
            a, b = _runs(F, topo, es)
            first = topo.EF[es, 0] == ps
            a, b = np.where(first, a, b), np.where(first, b, a)     # the edge as it runs in the parent
            axis = P3[b] - P3[a]
            axis /= np.linalg.norm(axis, axis=1, keepdims=True)
            Rl = rodrigues(axis, -edge_angle[es])
            R[fs] = R[ps] @ Rl
            pa = P3[a]
            t[fs] = np.einsum("kij,kj->ki", R[ps], pa - np.einsum("kij,kj->ki", Rl, pa)) + t[ps]
    fv = np.einsum("mij,mkj->mki", R, P3[F]) + t[:, None, :]
    V = np.zeros_like(P3)
    cnt = np.zeros(len(P3))
    np.add.at(V, F.ravel(), fv.reshape(-1, 3))
    np.add.at(cnt, F.ravel(), 1)
    V[cnt > 0] /= cnt[cnt > 0, None]
    V[cnt == 0] = P3[cnt == 0]
    closure = float(np.max(np.linalg.norm(fv - V[F], axis=2), initial=0.0))
    return Refolded(vertices=V, face_vertices=fv, closure_error_max=closure)


def relax_by_angles(P: np.ndarray, F: np.ndarray, edge_angle: np.ndarray, hinge: np.ndarray,
                    start: Refolded | None = None, topo: Topology | None = None, iterations: int = 60,
                    hinge_weight: float = 0.1, panel_weight: float = 1e3, tol: float = 1e-8) -> np.ndarray:
    """The least-squares folded state (n, 3) of angles whose loops disagree (local/global, ARAP style).

    Minimizes over vertex positions V and one rotation R_f per face
    ``sum_f sum_(i,j) in f |(V_i - V_j) - R_f (P_i - P_j)|^2 + sum_edges w_e |R_f2 - R_f1 Rot(e, -angle_e)|^2_F``
    with ``w_e = hinge_weight`` times the mean squared edge length at a hinge (``hinge`` True) and
    ``panel_weight`` times that where two faces of one panel meet (angle 0, not a hinge). Starts from ``start``
    (the tree fold by default); stops when no vertex moves by more than ``tol`` times the pattern's size.
    """
    F = np.asarray(F, dtype=np.int64)
    n, m = len(P), len(F)
    topo = topo or topology(F, n)
    start = start or fold_by_angles(P, F, edge_angle, topo)
    P3 = np.column_stack([np.asarray(P, dtype=np.float64)[:, :2], np.zeros(n)])
    inner = np.flatnonzero(topo.EF[:, 1] >= 0)
    f1, f2 = topo.EF[inner, 0], topo.EF[inner, 1]
    a, b = _runs(F, topo, inner)
    axis = P3[b] - P3[a]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    Rl = rodrigues(axis, -edge_angle[inner])
    ii = F[:, [0, 1, 2]].ravel()
    jj = F[:, [1, 2, 0]].ravel()
    dP = P3[ii] - P3[jj]
    scale2 = float(np.mean(np.sum(dP ** 2, axis=1)))
    w = np.where(np.asarray(hinge, dtype=bool)[inner], hinge_weight, panel_weight) * scale2
    size = float(np.ptp(P3[:, :2], axis=0).max()) if n else 1.0
    rows = np.r_[ii, jj, ii, jj]
    cols = np.r_[ii, jj, jj, ii]
    vals = np.r_[np.ones(len(ii)), np.ones(len(ii)), -np.ones(len(ii)), -np.ones(len(ii))]
    used = np.zeros(n, dtype=bool)
    used[F.ravel()] = True
    pin = int(F[0, 0])
    L = sp.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsc()
    L = L + sp.csc_matrix((np.where(~used, 1.0, 0.0) + (np.arange(n) == pin) * 1.0, (np.arange(n), np.arange(n))),
                          shape=(n, n))
    lu = sp.linalg.splu(L.tocsc())
    V = start.vertices.copy()
    Pc = P3[F] - P3[F].mean(1, keepdims=True)
    Vc = start.face_vertices - start.face_vertices.mean(1, keepdims=True)
    R = nearest_rotations(np.matmul(Vc.transpose(0, 2, 1), Pc))
    H = len(inner)
    S1 = sp.coo_matrix((w, (f1, np.arange(H))), shape=(m, H)).tocsr()
    S2 = sp.coo_matrix((w, (f2, np.arange(H))), shape=(m, H)).tocsr()
    E3 = len(ii)
    D = sp.coo_matrix((np.r_[np.ones(E3), -np.ones(E3)], (np.r_[ii, jj], np.r_[np.arange(E3), np.arange(E3)])),
                      shape=(n, E3)).tocsr()
    half_face = np.repeat(np.arange(m), 3)
    RlT = Rl.transpose(0, 2, 1)
    for _ in range(iterations):
        Vc = V[F] - V[F].mean(1, keepdims=True)
        M = np.matmul(Vc.transpose(0, 2, 1), Pc)
        M += (S1 @ np.matmul(R[f2], RlT).reshape(H, 9)).reshape(m, 3, 3)
        M += (S2 @ np.matmul(R[f1], Rl).reshape(H, 9)).reshape(m, 3, 3)
        R = nearest_rotations(M)
        rhs = np.matmul(R[half_face], dP[:, :, None])[:, :, 0]
        B = D @ rhs
        B[pin] += V[pin]
        Vn = lu.solve(B)
        Vn[~used] = P3[~used]
        step = float(np.abs(Vn - V).max())
        V = Vn
        if step <= tol * size:
            break
    return V
