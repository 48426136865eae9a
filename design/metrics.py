"""The paper's metrics over arrays (section 2.2): E_flt, E_iso, E_rgd, E_apx, and relative edge mismatch."""

from __future__ import annotations

import numpy as np

from design.angle_sums import angle_sums
from design.topology import topology


def e_flt(V: np.ndarray, F: np.ndarray, topo=None) -> float:
    """Equation 2: sum over interior vertices of (theta(v) - 2 pi)^2, in rad^2. ``topo``: F's topology, if known."""
    inner = ~(topo or topology(F, len(V))).boundary_vertex
    return float(((angle_sums(V, F)[inner] - 2 * np.pi) ** 2).sum())


def edge_lengths(V: np.ndarray, E: np.ndarray) -> np.ndarray:
    return np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)


def e_iso(X: np.ndarray, P: np.ndarray, F: np.ndarray, topo=None) -> float:
    """Equation 1: sum over edges of (|v_s v_q| - |p_s p_q|)^2, in length^2."""
    E = (topo or topology(F, len(X))).E
    return float(((edge_lengths(X, E) - edge_lengths(_as3(P), E)) ** 2).sum())


def isometry_error(X: np.ndarray, P: np.ndarray, F: np.ndarray, topo=None) -> tuple[float, float]:
    """(mean, max) over edges of |l3 - l2| / l3: relative edge-length mismatch of folded shape and pattern."""
    E = (topo or topology(F, len(X))).E
    l3, l2 = edge_lengths(X, E), edge_lengths(_as3(P), E)
    rel = np.abs(l3 - l2) / np.maximum(l3, 1e-300)
    return float(rel.mean()), float(rel.max())


def _as3(P):
    P = np.asarray(P, dtype=np.float64)
    return P if P.shape[1] == 3 else np.column_stack([P, np.zeros(len(P))])


def _affine_with_normal(Y: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3, 3) matrices [y1 - y4, y2 - y4, y3 - y4] with y4 the centroid plus the unit normal (paper, Remark 4)."""
    T = Y[F]
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    y4 = T.mean(axis=1) + n
    return (T - y4[:, None, :]).transpose(0, 2, 1)


def e_rgd(P: np.ndarray, X: np.ndarray, F: np.ndarray) -> float:
    """Equation 3: sum_k |T_k - R_k|_F^2 with T_k = Xhat_k Phat_k^-1 (pattern to folded), R_k its nearest rotation.

    Dimensionless; the accessory fourth point lies one unit along each face's normal, as in the paper.
    """
    A = _affine_with_normal(_as3(P), F)
    B = _affine_with_normal(np.asarray(X, dtype=np.float64), F)
    T = B @ np.linalg.inv(A)
    U, _, Vt = np.linalg.svd(T)
    d = np.sign(np.linalg.det(U @ Vt))
    U[:, :, 2] *= d[:, None]
    R = U @ Vt
    return float(((T - R) ** 2).sum())


def e_apx(X: np.ndarray, target: np.ndarray) -> float:
    """Equation 4: sum_i |v_i - v'_i|^2, in length^2."""
    return float(((np.asarray(X) - np.asarray(target)) ** 2).sum())


def signed_areas_2d(P: np.ndarray, F: np.ndarray) -> np.ndarray:
    a = np.asarray(P)[:, :2][F]
    return 0.5 * ((a[:, 1, 0] - a[:, 0, 0]) * (a[:, 2, 1] - a[:, 0, 1])
                  - (a[:, 1, 1] - a[:, 0, 1]) * (a[:, 2, 0] - a[:, 0, 0]))


def flipped_faces(P: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Indices of pattern faces that are not counter-clockwise (signed area <= 0)."""
    return np.flatnonzero(signed_areas_2d(P, F) <= 0)
