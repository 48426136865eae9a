"""Hausdorff distance between two surfaces, as the Metro tool measures it: area-weighted samples on each surface
(plus its vertices), exact point-to-surface distance to the other, mean and max, both directions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from design.closest_point import ClosestPoint


def sample_surface(V: np.ndarray, F: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """(n + len(V), 3) area-weighted uniform samples on the triangles, followed by the vertices."""
    rng = np.random.default_rng(seed)
    T = V[F]
    area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1)
    f = rng.choice(len(F), size=n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    P = (1 - s)[:, None] * T[f, 0] + (s * (1 - r2))[:, None] * T[f, 1] + (s * r2)[:, None] * T[f, 2]
    return np.vstack([P, V])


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
        del d["mean"], d["max"]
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
