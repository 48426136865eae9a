"""Fold a given pattern exactly: the folded shape nearest a start whose every edge has the pattern's length.

The robust half of the exactification (design.optimize): where the folded shape is too far from developable for
the angle-sum projection (collapsed panels, spikes), the pattern is kept and the fold is made to match it.
Levenberg-Marquardt on g_e(X) = |x_i - x_j|^2 / L_e^2 - 1 over all edges, in vertex space:

    (G^T G + mu W) dX = -G^T g

G is the (E, 3n) Jacobian; G^T G has the one-ring pattern of a vector Laplacian and is factored by CHOLMOD. A
solution always exists (the flat pattern itself), so the iteration cannot be asked the impossible; mu W keeps the
out-of-plane directions of nearly flat regions, where the edge lengths say nothing to first order, damped.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from design.cholesky import SparseCholesky
from design.frames import vertex_areas
from design.topology import topology

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class IsometricFoldResult:
    X: np.ndarray
    iterations: int
    max_rel_error: float   # largest | |x_i - x_j| / L_e - 1 |
    converged: bool


def _residual(X, E, L2):
    d = X[E[:, 0]] - X[E[:, 1]]
    return (d * d).sum(1) / L2 - 1.0, d


def isometric_fold(X0: np.ndarray, P: np.ndarray, F: np.ndarray, tol: float = 1e-10, max_iterations: int = 200,
                   progress=None) -> IsometricFoldResult:
    """Nearest shape to X0 (by damped Gauss-Newton steps) whose edges have the lengths of pattern P (n, 2)."""
    n = len(X0)
    E = topology(F, n).E
    P3 = np.column_stack([np.asarray(P)[:, :2], np.zeros(n)])
    L2 = ((P3[E[:, 0]] - P3[E[:, 1]]) ** 2).sum(1)
    w = vertex_areas(P3, F)
    w = w / w.mean()
    X = np.asarray(X0, dtype=np.float64).copy()
    g, d = _residual(X, E, L2)
    mu = 1e-3
    i0, j0 = E[:, 0], E[:, 1]
    rows_i = 3 * i0[:, None] + np.arange(3)
    rows_j = 3 * j0[:, None] + np.arange(3)
    it = 0
    for it in range(1, max_iterations + 1):
        err = float(np.abs(np.sqrt(np.maximum(g + 1.0, 0.0)) - 1.0).max())
        if err <= tol:
            it -= 1
            break
        # row e of G: 2 d / L2 at vertex i, -2 d / L2 at vertex j
        c = 2.0 * d / L2[:, None]
        B = c[:, :, None] * c[:, None, :]  # (E, 3, 3) = G_i^T G_i block
        ri = np.repeat(rows_i, 3, axis=1).ravel()
        ci = np.tile(rows_i, (1, 3)).ravel()
        rj = np.repeat(rows_j, 3, axis=1).ravel()
        cj = np.tile(rows_j, (1, 3)).ravel()
        b = B.ravel()
        H = sp.csr_matrix((np.concatenate([b, b, -b, -b]),
                           (np.concatenate([ri, rj, ri, rj]), np.concatenate([ci, cj, cj, ci]))), shape=(3 * n, 3 * n))
        grad = np.zeros((n, 3))
        np.add.at(grad, i0, c * g[:, None])
        np.add.at(grad, j0, -c * g[:, None])
        grad = grad.ravel()
        Wd = np.repeat(w, 3)
        f0 = float(g @ g)
        scale = float(H.diagonal().mean())
        for _ in range(16):
            step = SparseCholesky(H + sp.diags(mu * scale * Wd)).solve(-grad)
            Xn = X + step.reshape(n, 3)
            gn, dn = _residual(Xn, E, L2)
            if float(gn @ gn) < f0:
                mu = max(mu / 5, 1e-12)
                break
            mu *= 10
        else:
            log.warning("isometric fold stalled at relative edge error %.3g", err)
            break
        X, g, d = Xn, gn, dn
        if progress and it % 5 == 0:
            progress("isometry", None, f"fold to the pattern, step {it}: largest edge error "
                     f"{float(np.abs(np.sqrt(np.maximum(g + 1, 0)) - 1).max()):.2e}")
    err = float(np.abs(np.sqrt(np.maximum(g + 1.0, 0.0)) - 1.0).max())
    return IsometricFoldResult(X=X, iterations=it, max_rel_error=err, converged=err <= 10 * tol)
