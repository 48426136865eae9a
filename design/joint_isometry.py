"""Make a near-isometric (pattern, folded shape) pair exactly isometric by moving both at once.

The other finishers of design.optimize hold one side fixed: the angle-sum projection moves the folded shape only
(its constraints are of second order at nearly flat vertices, so Gauss-Newton crawls there), and the edge-length
fold keeps the pattern (a flat pattern folds in only B - 3 ways, B its boundary vertices, so an isometric fold
near a curved target is rare). Here the unknowns are the folded shape X (n, 3) and the pattern P (n, 2) together,
and the residual of edge e = (i, j) is

    g_e = (|x_i - x_j|^2 - |p_i - p_j|^2) / L_e^2,   L_e the pattern's length at the start,

which an isometric pair zeroes whatever its shape: the solution set is every developable shape with its layout,
so there is almost always one close by. Levenberg-Marquardt with Marquardt's diagonal scaling, (J^T J + mu
diag(J^T J)) dz = -J^T g: with the input's sliver triangles (edges 1/50 of the median) a scalar damping leaves
the long edges' rows swamped and the iteration stalls; the scaled one does not. A step that would flip a
pattern triangle is refused like one that raises the residual, so the pattern stays flip-free.

The step is solved in edge space: with D = mu diag(J^T J) + floor, (J^T J + D) s = -J^T g is the same as
s = -D^-1 J^T y, (J D^-1 J^T + I) y = g. That system has one row per edge (about 3n) where J^T J has 5n, and
fewer nonzeros per row (the edges that share a vertex). On the face with four boundary cuts (86k unknowns, 51k
edges) it factors in 0.5 s where J^T J took 2 s (benchmarks/results_cuts.md). It is assembled on its fixed
pattern (design.cholesky.RowGramAssembly) and factored by design.cholesky.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from design.cholesky import RowGramAssembly, factor_again
from design.metrics import signed_areas_2d
from design.topology import topology

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class JointResult:
    X: np.ndarray
    P: np.ndarray
    iterations: int
    max_rel_error: float   # largest | |x_i - x_j| / |p_i - p_j| - 1 |
    converged: bool


def joint_isometry(X0: np.ndarray, P0: np.ndarray, F: np.ndarray, tol: float = 1e-9, max_iterations: int = 80,
                   progress=None) -> JointResult:
    """The isometric pair nearest (X0, P0) that Levenberg-Marquardt finds; see the module docstring.

    Stops when the largest relative edge mismatch is below ``tol``, when the residual norm has dropped by less
    than 2 % over six steps, or after ``max_iterations`` steps.
    """
    n = len(X0)
    E = topology(F, n).E
    X = np.asarray(X0, dtype=np.float64).copy()
    P = np.asarray(P0, dtype=np.float64)[:, :2].copy()
    i, j = E[:, 0], E[:, 1]
    dp = P[i] - P[j]
    L2 = (dp * dp).sum(1)
    cols = np.column_stack([3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2,
                            3 * n + 2 * i, 3 * n + 2 * i + 1, 3 * n + 2 * j, 3 * n + 2 * j + 1])
    size = 5 * n
    asm = RowGramAssembly(cols, size)
    ones = np.ones(len(E))
    ok0 = signed_areas_2d(P, F) > 0

    def residual(X, P):
        dx = X[i] - X[j]
        dp = P[i] - P[j]
        return ((dx * dx).sum(1) - (dp * dp).sum(1)) / L2, dx, dp

    def rel(dx, dp):
        return float(np.abs(np.sqrt((dx * dx).sum(1) / np.maximum((dp * dp).sum(1), 1e-300)) - 1.0).max())

    g, dx, dp = residual(X, P)
    err = rel(dx, dp)
    mu = 1e-4
    factor = None
    norms = []
    it = 0
    for it in range(1, max_iterations + 1):
        if err <= tol:
            it -= 1
            break
        norms.append(float(g @ g))
        if len(norms) > 6 and norms[-1] > 0.98 * norms[-7]:
            break
        C = np.column_stack([2 * dx, -2 * dx, -2 * dp, 2 * dp]) / L2[:, None]  # row e of J at its 10 columns
        diag = np.bincount(cols.ravel(), weights=(C * C).ravel(), minlength=size)
        floor = 1e-9 * float(diag.mean())
        for _ in range(12):
            dinv = 1.0 / (mu * diag + floor)
            factor = factor_again(factor, asm.matrix(C, dinv, ones), upper_csc=True)
            y = factor.solve(g)
            s = -dinv * np.bincount(cols.ravel(), weights=(C * y[:, None]).ravel(), minlength=size)
            Xn = X + s[:3 * n].reshape(n, 3)
            Pn = P + s[3 * n:].reshape(n, 2)
            gn, dxn, dpn = residual(Xn, Pn)
            if float(gn @ gn) < norms[-1] and not (ok0 & (signed_areas_2d(Pn, F) <= 0)).any():
                mu = max(mu / 5, 1e-12)
                break
            mu *= 10
        else:
            log.info("joint isometry stalled at relative edge error %.3g", err)
            break
        X, P, g, dx, dp = Xn, Pn, gn, dxn, dpn
        err = rel(dx, dp)
        if progress and it % 5 == 0:
            progress("isometry", None, f"fold and pattern together, step {it}: largest edge error {err:.2e}")
    return JointResult(X=X, P=P, iterations=it, max_rel_error=err, converged=err <= 10 * tol)
