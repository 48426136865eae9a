"""Least squares conformal map (Levy et al. 2002): the start of the paper's elastic flattening (section 3.1)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from design.cholesky import SparseCholesky
from design.frames import GradientOperator, gradient_coefficients, local_frames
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
    g = GradientOperator(F, D, n)
    # residuals r1 = du/dx - dv/dy, r2 = du/dy + dv/dx, weighted by area: the normal matrix in blocks
    W = sp.diags(np.abs(A))
    G0, G1, G0T, G1T = g.G[0], g.G[1], g.GT[0], g.GT[1]
    Luu = G0T @ W @ G0 + G1T @ W @ G1
    Luv = (-(G0T @ W @ G1) + G1T @ W @ G0).tocsr()
    # the signed-area coupling cancels at interior vertices up to round-off; dropping those entries leaves two
    # copies of the mesh graph joined at the boundary, so the factorization costs about twice a Laplacian's
    # instead of ten times
    Luv.data[np.abs(Luv.data) <= 1e-9 * np.abs(Luv.data).max()] = 0.0
    Luv.eliminate_zeros()
    M = sp.bmat([[Luu, Luv], [Luv.T, Luu]], format="csr")
    a, b = _far_boundary_pair(V, F)
    dist = float(np.linalg.norm(V[a] - V[b]))
    pinned = np.array([a, b, n + a, n + b])
    pinned_val = np.array([0.0, dist, 0.0, 0.0])
    keep = np.ones(2 * n, dtype=bool)
    keep[pinned] = False
    free = np.flatnonzero(keep)
    Mf = M[free]
    rhs = -(Mf[:, pinned] @ pinned_val)
    x = np.empty(2 * n)
    x[pinned] = pinned_val
    x[free] = SparseCholesky(Mf[:, free]).solve(rhs)
    return np.column_stack([x[:n], x[n:]])


