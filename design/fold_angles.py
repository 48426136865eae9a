"""Signed fold angles of the hinges (every interior edge) of a folded shape.

Pattern faces are counter-clockwise seen from +z, the front of the sheet. For a hinge between faces f1 and f2 with
folded normals n1, n2 and the shared edge direction e as it runs in f1:
``angle = atan2(dot(cross(n2, n1), e), dot(n1, n2))``. Positive: valley seen from the front (the panels rise toward
the front side); negative: mountain; 0: flat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from design.topology import topology


@dataclass(frozen=True)
class Hinges:
    """Every hinge: its two vertex ids (as the edge runs in its first face), faces, signed angle, length."""

    v0: np.ndarray
    v1: np.ndarray
    f0: np.ndarray
    f1: np.ndarray
    angle_rad: np.ndarray
    length: np.ndarray


def fold_angles(X: np.ndarray, F: np.ndarray) -> Hinges:
    """Hinges of the folded shape X (n, 3) with faces F; the sign convention is in the module docstring."""
    topo = topology(F, len(X))
    inner = np.flatnonzero(topo.EF[:, 1] >= 0)
    f1, s1 = topo.EF[inner, 0], topo.EF_side[inner, 0]
    f2 = topo.EF[inner, 1]
    a = F[f1, s1]
    b = F[f1, (s1 + 1) % 3]
    T = X[F]
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    e = X[b] - X[a]
    length = np.linalg.norm(e, axis=1)
    e /= np.maximum(length, 1e-300)[:, None]
    n1, n2 = n[f1], n[f2]
    ang = np.arctan2((np.cross(n2, n1) * e).sum(1), (n1 * n2).sum(1))
    return Hinges(v0=a, v1=b, f0=f1, f1=f2, angle_rad=ang, length=length)
