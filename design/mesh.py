"""The mesh value type that crosses package lines: vertices and triangles, validated once, read-only."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh.

    Attributes
    ----------
    V : (n, 3) float64 array, read-only
        Vertex positions in model units.
    F : (m, 3) int64 array, read-only
        Triangles as vertex indices, counter-clockwise seen from the side the normal points to.
    """

    V: np.ndarray
    F: np.ndarray

    def __post_init__(self):
        V = np.array(self.V, dtype=np.float64, copy=True)
        F = np.array(self.F, dtype=np.int64, copy=True)
        if V.ndim != 2 or V.shape[1] not in (2, 3):
            raise ValueError(f"V must be (n, 3), got {V.shape}")
        if V.shape[1] == 2:
            V = np.column_stack([V, np.zeros(len(V))])
        if F.ndim != 2 or F.shape[1] != 3:
            raise ValueError(f"F must be (m, 3), got {F.shape}")
        if len(F) and (F.min() < 0 or F.max() >= len(V)):
            raise ValueError("F refers to a vertex that does not exist")
        V.flags.writeable = False
        F.flags.writeable = False
        object.__setattr__(self, "V", V)
        object.__setattr__(self, "F", F)

    @property
    def bbox_diagonal(self) -> float:
        return float(np.linalg.norm(self.V.max(0) - self.V.min(0))) if len(self.V) else 0.0
