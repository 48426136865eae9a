"""Exact closest points on a triangle mesh for many query points (libigl's AABB tree).

libigl is a dependency for this: an AABB-tree query in C++ is 50-150x faster here than a k-d tree over
centroids with exact refinement in numpy, and Hausdorff sampling and the surface pull of the isometric fold
query hundreds of thousands of points.
"""

from __future__ import annotations

import numpy as np


class ClosestPoint:
    """Closest-point queries on one mesh (V, F)."""

    def __init__(self, V: np.ndarray, F: np.ndarray):
        import igl

        self._igl = igl
        self.V = np.ascontiguousarray(V, dtype=np.float64)
        self.F = np.ascontiguousarray(F, dtype=np.int64)
        self.tree = igl.AABB()
        self.tree.init(self.V, self.F)
        T = self.V[self.F]
        n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
        self.face_normal = n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]

    def query(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(distance (k,), closest point (k, 3), face index (k,)) for query points P (k, 3)."""
        P = np.ascontiguousarray(P, dtype=np.float64)
        d2, face, point = self.tree.squared_distance(self.V, self.F, P)
        return np.sqrt(np.maximum(d2, 0.0)), np.asarray(point), np.asarray(face, dtype=np.int64).ravel()
