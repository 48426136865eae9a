"""Projection of a folded shape onto the developable shapes near it: every interior vertex's angle sum = 2 pi.

The paper's weak form (flatten/fold with E_rgd) leaves edge mismatches of several percent. A pattern and folded
shape that are isometric face by face need the folded shape to be intrinsically flat; then its layout in the plane
(design.layout) is exact. This module finds the nearest such shape by Gauss-Newton steps of least (mass-weighted)
norm on the constraints c_v(X) = theta_v(X) - 2 pi:

    dX = -W^-1 J^T (J W^-1 J^T + mu I)^-1 c

J is sparse (one row per constrained vertex, its one-ring's coordinates), J W^-1 J^T has the two-ring pattern and is
factored by CHOLMOD at each step. Holes (from interior cuts) get virtual faces that close them, so the shape stays
simply connected for the layout and the rotation and translation holonomy around a hole closes too.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from design.angle_sums import corner_angles
from design.cholesky import SparseCholesky
from design.frames import vertex_areas
from design.topology import topology

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ProjectionResult:
    X: np.ndarray
    iterations: int
    max_defect_rad: float
    initial_max_defect_rad: float
    converged: bool


def _corner_gradients(X: np.ndarray, F: np.ndarray):
    """Corner angles (m, 3) and their gradients: G[k, j, r] (m, 3, 3, 3) = d angle(k, j) / d X[F[k, r]]."""
    P = X[F]
    ang = np.empty(F.shape)
    G = np.zeros((len(F), 3, 3, 3))
    for j in range(3):
        a, b = (j + 1) % 3, (j + 2) % 3
        e1 = P[:, a] - P[:, j]
        e2 = P[:, b] - P[:, j]
        cr = np.cross(e1, e2)
        s = np.linalg.norm(cr, axis=1)
        ang[:, j] = np.arctan2(s, (e1 * e2).sum(1))
        nrm = cr / np.maximum(s, 1e-300)[:, None]
        ga = -np.cross(nrm, e1) / (e1 * e1).sum(1)[:, None]
        gb = -np.cross(e2, nrm) / (e2 * e2).sum(1)[:, None]
        G[:, j, a] = ga
        G[:, j, b] = gb
        G[:, j, j] = -(ga + gb)
    return ang, G


class AngleSumConstraints:
    """theta_v(X) - 2 pi for the interior vertices of (F + virtual faces), and its sparse Jacobian."""

    def __init__(self, F: np.ndarray, n: int, virtual_faces: np.ndarray | None = None):
        Fall = F if virtual_faces is None or len(virtual_faces) == 0 else np.vstack([F, virtual_faces])
        self.F = np.asarray(Fall, dtype=np.int64)
        self.n = n
        topo = topology(self.F, n)
        self.vertices = np.flatnonzero(~topo.boundary_vertex & (np.bincount(self.F.ravel(), minlength=n) > 0))
        self.row = -np.ones(n, dtype=np.int64)
        self.row[self.vertices] = np.arange(len(self.vertices))

    def values(self, X: np.ndarray) -> np.ndarray:
        theta = np.bincount(self.F.ravel(), weights=corner_angles(X, self.F).ravel(), minlength=self.n)
        return theta[self.vertices] - 2 * np.pi

    def jacobian(self, X: np.ndarray) -> tuple[np.ndarray, sp.csr_matrix]:
        ang, G = _corner_gradients(X, self.F)
        theta = np.bincount(self.F.ravel(), weights=ang.ravel(), minlength=self.n)
        c = theta[self.vertices] - 2 * np.pi
        m = len(self.F)
        r = self.row[self.F]  # (m, 3) constraint row of each corner's vertex
        rows = np.broadcast_to(r[:, :, None, None], (m, 3, 3, 3))
        cols = 3 * self.F[:, None, :, None] + np.arange(3)[None, None, None, :]
        cols = np.broadcast_to(cols, (m, 3, 3, 3))
        keep = rows >= 0
        J = sp.csr_matrix((G[keep], (rows[keep], cols[keep])), shape=(len(self.vertices), 3 * self.n))
        return c, J


def project_developable(X0: np.ndarray, F: np.ndarray, virtual_faces: np.ndarray | None = None,
                        tol_rad: float = 1e-11, max_iterations: int = 40, progress=None) -> ProjectionResult:
    """Nearest (in the mass-weighted norm) shape to X0 whose constrained angle sums are 2 pi, by Gauss-Newton.

    Parameters
    ----------
    X0 : (n, 3) float
    F : (m, 3) int
    virtual_faces : (k, 3) int, optional
        Faces that close holes; they count in the angle sums but are not part of the surface.
    tol_rad : float
        Stop when the largest angle defect is below this.
    """
    n = len(X0)
    cons = AngleSumConstraints(F, n, virtual_faces)
    X = np.asarray(X0, dtype=np.float64).copy()
    w = vertex_areas(X, F)
    w = np.where(w > 0, w / w[w > 0].mean(), 1.0)
    winv = np.repeat(1.0 / w, 3)
    c, J = cons.jacobian(X)
    first = float(np.abs(c).max()) if len(c) else 0.0
    it = 0
    damping = 1e-8
    history = []
    for it in range(1, max_iterations + 1):
        cmax = float(np.abs(c).max()) if len(c) else 0.0
        if cmax <= tol_rad:
            it -= 1
            break
        history.append(cmax)
        if len(history) > 3 and min(history[-3:]) > 0.9 * min(history[:-3]):
            log.info("developable projection stagnates at max defect %.3g rad", cmax)
            break  # a local minimum of the residual: design.isometric_fold finishes from here
        JW = J.multiply(winv[None, :]).tocsr()
        A = (JW @ J.T).tocsr()
        scale = float(A.diagonal().mean()) if A.shape[0] else 1.0
        norm0 = float(np.linalg.norm(c))
        # Levenberg-Marquardt on the constraint residual: damping grows on a failed step, shrinks on success
        factor = None
        for _ in range(12):
            H = A + sp.identity(A.shape[0]) * (damping * scale)
            factor = SparseCholesky(H) if factor is None else factor.refactor(H)
            y = factor.solve(c)
            Xn = X - (JW.T @ y).reshape(n, 3)
            cn = cons.values(Xn)
            if np.linalg.norm(cn) < norm0:
                damping = max(damping / 4, 1e-12)
                break
            damping *= 8
        else:
            log.warning("developable projection stalled at max defect %.3g rad", cmax)
            break
        X = Xn
        c, J = cons.jacobian(X)
        if progress:
            progress("isometry", None, f"step {it}: largest angle defect {float(np.abs(c).max()):.2e} rad")
    cmax = float(np.abs(c).max()) if len(c) else 0.0
    return ProjectionResult(X=X, iterations=it, max_defect_rad=cmax, initial_max_defect_rad=first,
                            converged=cmax <= tol_rad * 10)
