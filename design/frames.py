"""Per-face local frames and gradient operators shared by LSCM, flattening and folding.

For face k with rest corners q0, q1, q2 (2D), the map to target corners x_j has Jacobian
J_k = X_k^T D_k, where X_k is the (3, d) matrix of target corners and D_k the (3, 2) matrix below.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def local_frames(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3, 2) each 3D triangle laid isometrically in its own plane: q0 = 0, q1 on the +x axis, q2 above it."""
    P = V[F]
    e1 = P[:, 1] - P[:, 0]
    e2 = P[:, 2] - P[:, 0]
    l1 = np.linalg.norm(e1, axis=1)
    u = e1 / l1[:, None]
    x2 = (e2 * u).sum(axis=1)
    y2 = np.linalg.norm(e2 - x2[:, None] * u, axis=1)
    Q = np.zeros((len(F), 3, 2))
    Q[:, 1, 0] = l1
    Q[:, 2, 0] = x2
    Q[:, 2, 1] = y2
    return Q


def gradient_coefficients(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """D (m, 3, 2) with J = X^T D for rest corners Q (m, 3, 2); and the signed rest areas (m,)."""
    E = np.stack([Q[:, 1] - Q[:, 0], Q[:, 2] - Q[:, 0]], axis=2)  # (m, 2, 2) columns are edges
    det = E[:, 0, 0] * E[:, 1, 1] - E[:, 0, 1] * E[:, 1, 0]
    inv = np.empty_like(E)
    inv[:, 0, 0] = E[:, 1, 1] / det
    inv[:, 0, 1] = -E[:, 0, 1] / det
    inv[:, 1, 0] = -E[:, 1, 0] / det
    inv[:, 1, 1] = E[:, 0, 0] / det
    S = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    D = S[None] @ inv
    return D, 0.5 * det


def vertex_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(n,) barycentric (lumped) vertex areas: a third of each incident face's area."""
    P = V[F]
    a = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
    return np.bincount(F.ravel(), weights=np.repeat(a / 3.0, 3), minlength=len(V))


class GradientOperator:
    """The per-face gradient as two sparse (m, n) matrices G0, G1 (d/dx and d/dy in each face's rest frame).

    ``jacobians(X)`` gives J (m, d, 2) with J[k, :, c] = (G_c X)[k]; ``rhs(W)`` gives sum_k D_k W_k^T assembled
    (n, d) for W (m, d, 2). Sparse mat-vecs: about 10 times faster than the batched einsum/bincount forms at 200k
    faces.
    """

    def __init__(self, F: np.ndarray, D: np.ndarray, n: int):
        m = len(F)
        rows = np.repeat(np.arange(m), 3)
        self.m = m
        self.G = [sp.csr_matrix((D[:, :, c].ravel(), (rows, F.ravel())), shape=(m, n)) for c in range(2)]
        self.GT = [g.T.tocsr() for g in self.G]
        # both columns at once, one sparse product each way: (2m, n) and (n, 2m); the local/global steps use these
        self.Gs = sp.vstack(self.G, format="csr")
        self.GsT = self.Gs.T.tocsr()

    def jacobians(self, X: np.ndarray) -> np.ndarray:
        return np.stack([self.G[0] @ X, self.G[1] @ X], axis=2)

    def rhs(self, W: np.ndarray) -> np.ndarray:
        return self.GT[0] @ W[:, :, 0] + self.GT[1] @ W[:, :, 1]

    def laplacian(self, A: np.ndarray) -> sp.csr_matrix:
        Ad = sp.diags(A)
        return (self.GT[0] @ Ad @ self.G[0] + self.GT[1] @ Ad @ self.G[1]).tocsr()
