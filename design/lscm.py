"""Least squares conformal map (Levy et al. 2002): the start of the paper's elastic flattening (section 3.1)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from design.cholesky import SparseCholesky
from design.frames import gradient_coefficients, local_frames
from design.topology import boundary_loops


def _far_boundary_pair(V: np.ndarray, F: np.ndarray) -> tuple[int, int]:
    loop = np.concatenate(boundary_loops(F, len(V)))
    a = loop[np.argmax(np.linalg.norm(V[loop] - V[loop[0]], axis=1))]
    b = loop[np.argmax(np.linalg.norm(V[loop] - V[a], axis=1))]
    return int(a), int(b)


def lscm(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(n, 2) conformal flattening of a disk-like mesh, two far-apart boundary vertices pinned at their 3D distance.

    Minimizes sum_k A_k |J_k - J_k^c|^2 where J^c is the conformal part; orientation follows the faces'
    (counter-clockwise faces stay counter-clockwise).
    """
    n = len(V)
    Q = local_frames(V, F)
    D, A = gradient_coefficients(Q)
    w = np.sqrt(np.abs(A))
    m = len(F)
    # residuals r1 = du/dx - dv/dy, r2 = du/dy + dv/dx; unknowns [u (n), v (n)]
    rows, cols, vals = [], [], []
    ar = np.arange(m)
    for j in range(3):
        vj = F[:, j]
        rows += [ar, ar, m + ar, m + ar]
        cols += [vj, n + vj, vj, n + vj]
        vals += [w * D[:, j, 0], -w * D[:, j, 1], w * D[:, j, 1], w * D[:, j, 0]]
    M = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(2 * m, 2 * n))
    a, b = _far_boundary_pair(V, F)
    dist = float(np.linalg.norm(V[a] - V[b]))
    pinned = np.array([a, b, n + a, n + b])
    pinned_val = np.array([0.0, dist, 0.0, 0.0])
    free = np.setdiff1d(np.arange(2 * n), pinned)
    Mf, Mp = M[:, free], M[:, pinned]
    rhs = -(Mf.T @ (Mp @ pinned_val))
    x = np.empty(2 * n)
    x[pinned] = pinned_val
    x[free] = SparseCholesky((Mf.T @ Mf).tocsr()).solve(rhs)
    return np.column_stack([x[:n], x[n:]])
