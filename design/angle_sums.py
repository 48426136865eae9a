"""Corner angles, angle sums theta(v) and the vertex classes of the paper's section 2.2 and 4."""

from __future__ import annotations

import numpy as np

ELLIPTIC, FLATTENABLE, HYPERBOLIC, BOUNDARY = 0, 1, 2, 3


def corner_angles(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3) interior angle of face k at its corner j, in radians (atan2 form: accurate near 0 and pi)."""
    P = V[F]
    out = np.empty(F.shape)
    for j in range(3):
        e1 = P[:, (j + 1) % 3] - P[:, j]
        e2 = P[:, (j + 2) % 3] - P[:, j]
        cr = np.cross(e1, e2)
        sin = np.linalg.norm(cr, axis=1) if cr.ndim == 2 else np.abs(cr)
        out[:, j] = np.arctan2(sin, (e1 * e2).sum(axis=1))
    return out


def angle_sums(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(n,) sum of corner angles at every vertex, theta(v). Flattenable interior vertices have theta = 2 pi."""
    return np.bincount(F.ravel(), weights=corner_angles(V, F).ravel(), minlength=len(V))


def vertex_classes(theta: np.ndarray, boundary_vertex: np.ndarray, xi_rad: float = np.pi / 16) -> np.ndarray:
    """Classify vertices: ELLIPTIC (theta < 2 pi - xi), HYPERBOLIC (theta > 2 pi + xi), FLATTENABLE within the
    xi band, BOUNDARY for boundary vertices (they have no angle-sum condition)."""
    cls = np.full(len(theta), FLATTENABLE, dtype=np.int8)
    cls[theta < 2 * np.pi - xi_rad] = ELLIPTIC
    cls[theta > 2 * np.pi + xi_rad] = HYPERBOLIC
    cls[boundary_vertex] = BOUNDARY
    return cls
