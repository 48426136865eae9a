"""A pattern folded by given hinge angles: the shape a print makes when each hinge folds by what its width gives.

Folding from dihedral angles (docs/bundle-format.md's sign: positive = valley seen from the front): faces are
visited breadth-first over a spanning tree of the hinges; a child face takes its parent's rigid transform composed
with a rotation by ``-angle`` about the shared edge as it runs in the parent. Hinges off the tree close loops
around interior vertices; where the angles are not those of a real folded surface the loops disagree, and the
disagreement (``closure_error_max_mm``) is reported. Each vertex takes the mean of its faces' copies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components

from design.fold_angles import fold_angles
from design.rotations import nearest_rotations
from design.topology import Topology, edge_runs, topology


def _rotations(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues rotation matrices (k, 3, 3) about unit ``axis`` (k, 3) by ``angle`` (k,)."""
    x, y, z = axis.T
    c, s = np.cos(angle), np.sin(angle)
    C = 1 - c
    return np.stack([
        np.stack([c + x * x * C, x * y * C - z * s, x * z * C + y * s], -1),
        np.stack([y * x * C + z * s, c + y * y * C, y * z * C - x * s], -1),
        np.stack([z * x * C - y * s, z * y * C + x * s, c + z * z * C], -1),
    ], 1)


@dataclass(frozen=True)
class Folded:
    """A folded pattern: vertices (n, 3), per-face copies (m, 3, 3), the closure error over non-tree hinges (mm)."""

    vertices: np.ndarray
    face_vertices: np.ndarray
    closure_error_max: float
    n_components: int


def fold_pattern(P2: np.ndarray, F: np.ndarray, edge_angle: np.ndarray, topo: Topology | None = None) -> Folded:
    """Fold a flat pattern by a signed angle per edge (rad; boundary edges ignored).

    Parameters
    ----------
    P2 : (n, 2) float64 pattern vertices.
    F : (m, 3) int64 counter-clockwise triangles.
    edge_angle : (E,) float64, the fold angle of each edge of ``topo`` (0 = flat).
    topo : design.topology.Topology of F, built when not given.
    """
    F = np.asarray(F, np.int64)
    topo = topo or topology(F, len(P2))
    runs = edge_runs(F, topo)
    m = len(F)
    P = np.zeros((len(P2), 3))
    P[:, :2] = P2
    inner = np.flatnonzero(topo.EF[:, 1] >= 0)
    f1, f2 = topo.EF[inner, 0], topo.EF[inner, 1]
    G = coo_matrix((np.ones(2 * len(inner)), (np.r_[f1, f2], np.r_[f2, f1])), shape=(m, m)).tocsr()
    ncomp, labels = connected_components(G, directed=False)
    R = np.zeros((m, 3, 3))
    t = np.zeros((m, 3))
    done = np.zeros(m, bool)
    depth = np.full(m, -1)
    parent_edge = np.full(m, -1)
    pair_edge = {}
    for k, e in enumerate(inner):
        pair_edge[(int(f1[k]), int(f2[k]))] = e
        pair_edge[(int(f2[k]), int(f1[k]))] = e
    for c in range(ncomp):
        # root at the face nearest the component's centre: shorter chains accumulate less rounding
        members = np.nonzero(labels == c)[0]
        cen = P[F[members]].mean(1)
        root = int(members[np.argmin(np.linalg.norm(cen - cen.mean(0), axis=1))])
        order, pred = breadth_first_order(G, root, directed=False, return_predecessors=True)
        depth[root] = 0
        R[root] = np.eye(3)
        for f in order[1:]:
            depth[f] = depth[pred[f]] + 1
            parent_edge[f] = pair_edge[(int(pred[f]), int(f))]
        preds_all = pred
        for d in range(1, depth[order].max() + 1):
            fs = order[depth[order] == d]
            ps = preds_all[fs]
            es = parent_edge[fs]
            # the edge as it runs in the parent face
            a, b = runs[es, 0], runs[es, 1]
            in_first = topo.EF[es, 0] == ps
            a, b = np.where(in_first, a, b), np.where(in_first, b, a)
            axis = P[b] - P[a]
            axis /= np.linalg.norm(axis, axis=1, keepdims=True)
            Rl = _rotations(axis, -edge_angle[es])
            R[fs] = R[ps] @ Rl
            pa = P[a]
            t[fs] = np.einsum("kij,kj->ki", R[ps], pa - np.einsum("kij,kj->ki", Rl, pa)) + t[ps]
        done[order] = True
    fv = np.einsum("mij,mkj->mki", R, P[F]) + t[:, None, :]
    V = np.zeros((len(P), 3))
    cnt = np.zeros(len(P))
    np.add.at(V, F.ravel(), fv.reshape(-1, 3))
    np.add.at(cnt, F.ravel(), 1)
    V[cnt > 0] /= cnt[cnt > 0, None]
    V[cnt == 0] = P[cnt == 0]
    closure = float(np.max(np.linalg.norm(fv - V[F], axis=2), initial=0.0))
    return Folded(vertices=V, face_vertices=fv, closure_error_max=closure, n_components=int(ncomp))


def edge_fold_angles(V: np.ndarray, F: np.ndarray, topo: Topology) -> np.ndarray:
    """(E,) the signed fold angle of every edge of ``topo`` in the shape V (design.fold_angles), 0 on the boundary."""
    out = np.zeros(len(topo.E))
    out[topo.EF[:, 1] >= 0] = fold_angles(V, F, topo).angle_rad
    return out


def rigid_align(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A moved by the rotation and translation that best fit it onto B (Kabsch, corresponding rows)."""
    ca, cb = A.mean(0), B.mean(0)
    U, _, Vt = np.linalg.svd((A - ca).T @ (B - cb))
    D = np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))])
    return (A - ca) @ (U @ D @ Vt) + cb


def relax_fold(P2: np.ndarray, F: np.ndarray, edge_angle: np.ndarray, topo: Topology, start: Folded,
               iters: int = 40, hinge_weight: float = 10.0, tol: float = 1e-7,
               stiff: np.ndarray | None = None, stiff_weight: float = 1e3) -> np.ndarray:
    """A least-squares folded state for angles whose loops disagree (local/global, ARAP style).

    Minimizes, over vertex positions V and one rotation R_f per face,
    ``sum_f sum_(i,j) in f |(V_i - V_j) - R_f (P_i - P_j)|^2 + w * sum_hinges |R_f2 - R_f1 Rot(e, -angle)|^2_F``:
    panels stay rigid and each hinge keeps its angle as far as the loops allow. Starts from the tree fold.
    ``w = hinge_weight * mean squared edge length``, or ``stiff_weight`` times that length at the edges where
    ``stiff`` (E,) is True: where two faces of one flat panel meet (no hinge: they must not bend apart). Stops
    early when no vertex moves by more than ``tol`` times the pattern's size in an iteration. Returns V (n, 3).
    """
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu

    F = np.asarray(F, np.int64)
    n, m = len(P2), len(F)
    P = np.zeros((n, 3))
    P[:, :2] = P2
    inner = np.flatnonzero(topo.EF[:, 1] >= 0)
    f1, f2 = topo.EF[inner, 0], topo.EF[inner, 1]
    a, b = edge_runs(F, topo)[inner].T  # runs a -> b in f1
    axis = P[b] - P[a]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    Rl = _rotations(axis, -edge_angle[inner])
    ii = F[:, [0, 1, 2]].ravel()
    jj = F[:, [1, 2, 0]].ravel()
    dP = P[ii] - P[jj]  # (3m, 3)
    w = hinge_weight * float(np.mean(np.sum(dP ** 2, axis=1)))
    wh = np.full(len(inner), w)
    if stiff is not None:
        wh[np.asarray(stiff, dtype=bool)[inner]] = stiff_weight * w / hinge_weight
    scale = float(np.ptp(P2, axis=0).max()) if len(P2) else 1.0
    # global step matrix: the edge Laplacian, with vertex 0 of face 0 pinned (translation is free)
    rows = np.r_[ii, jj, ii, jj]
    cols = np.r_[ii, jj, jj, ii]
    vals = np.r_[np.ones(len(ii)), np.ones(len(ii)), -np.ones(len(ii)), -np.ones(len(ii))]
    L = coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsc()
    used = np.zeros(n, bool)
    used[F.ravel()] = True
    pin = int(F[0, 0])
    L = L + csc_matrix((np.where(~used, 1.0, 0.0) + (np.arange(n) == pin) * 1.0, (np.arange(n), np.arange(n))),
                       shape=(n, n))
    lu = splu(L.tocsc())
    V = start.vertices.copy()
    fv = start.face_vertices
    # initial rotations from the tree fold's faces
    Pc = P[F] - P[F].mean(1, keepdims=True)
    PcT = Pc  # (m, 3 vertices, 3)
    Vc = fv - fv.mean(1, keepdims=True)
    R = nearest_rotations(np.matmul(Vc.transpose(0, 2, 1), PcT))
    # sparse incidence: faces <- hinges (the coupling sums) and vertices <- half-edges (the global right side)
    H = len(inner)
    S1 = coo_matrix((wh, (f1, np.arange(H))), shape=(m, H)).tocsr()
    S2 = coo_matrix((wh, (f2, np.arange(H))), shape=(m, H)).tocsr()
    E3 = len(ii)
    D = coo_matrix((np.r_[np.ones(E3), -np.ones(E3)], (np.r_[ii, jj], np.r_[np.arange(E3), np.arange(E3)])),
                   shape=(n, E3)).tocsr()
    half_face = np.repeat(np.arange(m), 3)
    RlT = Rl.transpose(0, 2, 1)
    for _ in range(iters):
        Vc = V[F] - V[F].mean(1, keepdims=True)
        M = np.matmul(Vc.transpose(0, 2, 1), PcT)
        M += (S1 @ np.matmul(R[f2], RlT).reshape(H, 9)).reshape(m, 3, 3)   # R_f2 Rl^T
        M += (S2 @ np.matmul(R[f1], Rl).reshape(H, 9)).reshape(m, 3, 3)    # R_f1 Rl
        R = nearest_rotations(M)
        rhs = np.matmul(R[half_face], dP[:, :, None])[:, :, 0]              # R_f (P_i - P_j) per half-edge
        B = D @ rhs
        B[pin] += V[pin]
        V_new = lu.solve(B)
        V_new[~used] = P[~used]
        step = float(np.abs(V_new - V).max())
        V = V_new
        if step <= tol * scale:
            break
    return V
