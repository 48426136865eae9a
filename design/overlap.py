"""Global self-overlap check of a 2D pattern: which pairs of faces overlap, and by how much area.

Candidate pairs come from a spatial index (shapely's STR tree) over the triangles, not all pairs. Pairs that share
an edge cannot overlap when neither is flipped; pairs that only share a vertex can, at a boundary vertex whose
pattern angle sum exceeds 2 pi (a local overlap) or through a fold-over, so every candidate with positive
intersection area counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Overlap:
    pairs: np.ndarray   # (k, 2) face index pairs, i < j
    areas: np.ndarray   # (k,) overlapping area of each pair
    total_area: float   # sum of face areas

    @property
    def area(self) -> float:
        return float(self.areas.sum())

    @property
    def ratio(self) -> float:
        return self.area / self.total_area if self.total_area else 0.0


def pattern_overlaps(P: np.ndarray, F: np.ndarray, rel_tol: float = 1e-9) -> Overlap:
    """All overlapping face pairs of the pattern (P (n, 2), F (m, 3)) with their intersection areas."""
    import shapely

    P = np.asarray(P, dtype=np.float64)[:, :2]
    T = P[F]
    polys = shapely.polygons(np.concatenate([T, T[:, :1]], axis=1))
    area = np.abs(shapely.area(polys))
    tree = shapely.STRtree(polys)
    a, b = tree.query(polys, predicate="intersects")
    keep = a < b
    a, b = a[keep], b[keep]
    shared = (F[a][:, :, None] == F[b][:, None, :]).any(axis=2).sum(axis=1)
    cand = shared < 2  # edge-adjacent pairs are separated by their shared edge
    a, b = a[cand], b[cand]
    inter = shapely.area(shapely.intersection(polys[a], polys[b])) if len(a) else np.zeros(0)
    tol = rel_tol * np.minimum(area[a], area[b]) if len(a) else np.zeros(0)
    hit = inter > np.maximum(tol, 1e-300)
    return Overlap(pairs=np.column_stack([a[hit], b[hit]]).astype(np.int64), areas=inter[hit],
                   total_area=float(area.sum()))
