"""Hausdorff distance between two surfaces.

:func:`hausdorff` measures it as the Metro tool does: area-weighted random samples on each surface (plus its
vertices), exact point-to-surface distance to the other, mean and max, both directions: the design's figures.
:func:`grid_hausdorff` is the cheaper, deterministic estimate of the same: barycentric grids of points on both
surfaces, point to nearest point, with the grid's spacing as the bound on its sampling error (the fabrication
side's predicted-shape figures, which compare two meshes on the same faces).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from design.closest_point import ClosestPoint
from design.errors import DesignError
from design.topology import topology


def surface_points(V: np.ndarray, F: np.ndarray, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` area-weighted uniform random points on the triangles: points (n, 3) and the face of each (n,).

    Raises
    ------
    DesignError
        If the triangles have no area.
    """
    rng = np.random.default_rng(seed)
    T = V[F]
    area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
    if not area.sum() > 0:
        raise DesignError("the surface has zero area")
    f = rng.choice(len(F), size=n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    P = (1 - s)[:, None] * T[f, 0] + (s * (1 - r2))[:, None] * T[f, 1] + (s * r2)[:, None] * T[f, 2]
    return P, f


def sample_surface(V: np.ndarray, F: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """(n + len(V), 3) area-weighted uniform samples on the triangles (:func:`surface_points`), then the vertices."""
    return np.vstack([surface_points(V, F, n, seed)[0], V])


def grid_samples(V: np.ndarray, F: np.ndarray, max_points: int = 200_000) -> tuple[np.ndarray, int]:
    """Points on every face: a barycentric grid of ``k`` steps per edge (k >= 2: the vertices, the edge midpoints)
    plus the centroid, k as large as ``max_points`` allows (at most 8). Returns the points (p, 3) and k.

    At k = 2 the points shared by neighbouring faces are taken once: the used vertices, each edge's midpoint, each
    face's centroid.
    """
    k = int(max(2, min(8, np.sqrt(2 * max_points / max(len(F), 1)) - 1)))
    if k == 2:
        e = topology(F, len(V)).E
        used = np.unique(F)
        return np.concatenate([V[used], 0.5 * (V[e[:, 0]] + V[e[:, 1]]), V[F].mean(1)]), k
    w = [[1 - (i + j) / k, i / k, j / k] for i in range(k + 1) for j in range(k + 1 - i)] + [[1 / 3] * 3]
    return np.einsum("sk,mkd->msd", np.array(w), V[F]).reshape(-1, 3), k


@dataclass(frozen=True)
class Hausdorff:
    """Distances in model units and relative to the reference's bounding-box diagonal."""

    mean: float          # symmetric: average of the two directed means
    max: float           # symmetric: the larger directed maximum
    mean_a_to_b: float
    mean_b_to_a: float
    max_a_to_b: float
    max_b_to_a: float
    diagonal: float
    resolution: float | None = None  # grid_hausdorff: the longest sample spacing, a bound on the sampling error

    @property
    def mean_rel(self) -> float:
        return self.mean / self.diagonal

    @property
    def max_rel(self) -> float:
        return self.max / self.diagonal

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d.update(hausdorff_mean=self.mean, hausdorff_max=self.max, hausdorff_mean_rel=self.mean_rel,
                 hausdorff_max_rel=self.max_rel)
        del d["mean"], d["max"], d["resolution"]
        return d


def hausdorff(Va: np.ndarray, Fa: np.ndarray, Vb: np.ndarray, Fb: np.ndarray, samples: int = 20000,
              seed: int = 0, tree_b: ClosestPoint | None = None) -> Hausdorff:
    """Two-sided Hausdorff figures between surface A (e.g. the folded shape) and B (the input, the reference)."""
    dab = (tree_b or ClosestPoint(Vb, Fb)).query(sample_surface(Va, Fa, samples, seed))[0]
    dba = ClosestPoint(Va, Fa).query(sample_surface(Vb, Fb, samples, seed + 1))[0]
    diag = float(np.linalg.norm(Vb.max(0) - Vb.min(0)))
    return Hausdorff(mean=0.5 * (dab.mean() + dba.mean()), max=float(max(dab.max(), dba.max())),
                     mean_a_to_b=float(dab.mean()), mean_b_to_a=float(dba.mean()), max_a_to_b=float(dab.max()),
                     max_b_to_a=float(dba.max()), diagonal=diag)


def vertex_errors(X: np.ndarray, tree: ClosestPoint) -> np.ndarray:
    """(n,) distance of each vertex of X to the reference surface (the paper's per-vertex error for the tolerance)."""
    return tree.query(X)[0]


def grid_hausdorff(Va: np.ndarray, Fa: np.ndarray, Vb: np.ndarray, Fb: np.ndarray,
                   max_points: int = 200_000) -> Hausdorff:
    """Two-sided Hausdorff figures between surfaces A and B from :func:`grid_samples` of each, point to nearest
    point (a k-d tree): deterministic, and exact where the two surfaces share their vertices' positions.

    ``resolution`` is the longer of the two grids' spacings (the longest edge over its k), the bound on the
    sampling error; ``diagonal`` is the bounding-box diagonal of B's vertices that a face uses.
    """
    from scipy.spatial import cKDTree

    Va, Vb = np.asarray(Va, dtype=np.float64), np.asarray(Vb, dtype=np.float64)
    SA, ka = grid_samples(Va, Fa, max_points)
    SB, kb = grid_samples(Vb, Fb, max_points)
    dab, _ = cKDTree(SB).query(SA, workers=-1)
    dba, _ = cKDTree(SA).query(SB, workers=-1)
    spacing = max(float(np.max(np.linalg.norm(Va[Fa] - Va[Fa[:, [1, 2, 0]]], axis=2))) / ka,
                  float(np.max(np.linalg.norm(Vb[Fb] - Vb[Fb[:, [1, 2, 0]]], axis=2))) / kb)
    used = Vb[np.unique(Fb)]
    return Hausdorff(mean=float(0.5 * (dab.mean() + dba.mean())), max=float(max(dab.max(), dba.max())),
                     mean_a_to_b=float(dab.mean()), mean_b_to_a=float(dba.mean()), max_a_to_b=float(dab.max()),
                     max_b_to_a=float(dba.max()), diagonal=float(np.linalg.norm(np.ptp(used, axis=0))),
                     resolution=spacing)
