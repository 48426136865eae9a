"""Closed-form nearest rotations for batched 2x2 and 3x2 matrices (the local steps of flattening and folding).

Batched ``np.linalg.svd`` is 5-10 times slower than these on 100k faces.
"""

from __future__ import annotations

import numpy as np


def nearest_rotation_2x2(J: np.ndarray) -> np.ndarray:
    """(m, 2, 2) proper rotations R maximizing tr(R^T J): R = rot(atan2(J10 - J01, J00 + J11))."""
    a = J[:, 0, 0] + J[:, 1, 1]
    b = J[:, 1, 0] - J[:, 0, 1]
    r = np.hypot(a, b)
    zero = r == 0
    r[zero] = 1.0
    c, s = a / r, b / r
    c[zero] = 1.0
    R = np.empty((len(J), 2, 2))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1] = c, -s, s, c
    return R


def nearest_frame_3x2(J: np.ndarray) -> np.ndarray:
    """(m, 3, 2) matrices with orthonormal columns nearest to J (polar factor J (J^T J)^(-1/2)).

    Uses the closed-form square root of the 2x2 SPD matrix S = J^T J; faces where S is (nearly) singular fall back
    to an SVD.
    """
    a = (J[:, :, 0] ** 2).sum(1)
    b = (J[:, :, 0] * J[:, :, 1]).sum(1)
    c = (J[:, :, 1] ** 2).sum(1)
    det = np.maximum(a * c - b * b, 0.0)
    s = np.sqrt(det)
    t = np.sqrt(a + c + 2 * s)
    ok = s > 1e-12 * np.maximum(a + c, 1e-300)
    denom = np.where(ok, s * t, 1.0)
    inv = np.empty((len(J), 2, 2))
    inv[:, 0, 0] = (c + s) / denom
    inv[:, 0, 1] = -b / denom
    inv[:, 1, 0] = -b / denom
    inv[:, 1, 1] = (a + s) / denom
    R = J @ inv
    bad = np.flatnonzero(~ok)
    if len(bad):
        U, _, Vt = np.linalg.svd(J[bad], full_matrices=False)
        R[bad] = U @ Vt
    return R


def nearest_rotations(M: np.ndarray, iterations: int = 6) -> np.ndarray:
    """(m, 3, 3) proper rotations R maximizing tr(R^T M) for each M (m, 3, 3).

    The polar factor by Newton's iteration ``X <- (X + X^-T) / 2`` with closed-form 3x3 inverses (an order of
    magnitude faster than a batched SVD); matrices that are nearly singular or reflect fall back to the SVD.
    """
    X = M / np.maximum(np.linalg.norm(M, axis=(1, 2)), 1e-300)[:, None, None] * np.sqrt(3)
    good = _det3(X) > 1e-3
    Xg = X[good]
    for _ in range(iterations):
        Xg = 0.5 * (Xg + _inverse_transpose3(Xg))
    out = np.empty_like(M)
    out[good] = Xg
    bad = ~good | ~np.all(np.isfinite(out), axis=(1, 2))
    bad[good] |= np.abs(np.einsum("kij,kil->kjl", Xg, Xg) - np.eye(3)).max(axis=(1, 2)) > 1e-6
    if np.any(bad):
        U, _, Vt = np.linalg.svd(M[bad])
        d = np.sign(np.linalg.det(U @ Vt))
        U[:, :, 2] *= d[:, None]
        out[bad] = U @ Vt
    return out


def _det3(A: np.ndarray) -> np.ndarray:
    return (A[:, 0, 0] * (A[:, 1, 1] * A[:, 2, 2] - A[:, 1, 2] * A[:, 2, 1])
            - A[:, 0, 1] * (A[:, 1, 0] * A[:, 2, 2] - A[:, 1, 2] * A[:, 2, 0])
            + A[:, 0, 2] * (A[:, 1, 0] * A[:, 2, 1] - A[:, 1, 1] * A[:, 2, 0]))


def _inverse_transpose3(A: np.ndarray) -> np.ndarray:
    """Inverse transposes of 3x3 matrices: the cofactor matrix over the determinant."""
    C = np.cross(A[:, [1, 2, 0], :], A[:, [2, 0, 1], :])
    return C / _det3(A)[:, None, None]
