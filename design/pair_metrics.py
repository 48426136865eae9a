"""Every figure of a (pattern, folded shape) pair against the input mesh, as one value: :class:`PairMetrics`.

The solver compares designs by these figures (design.optimize.design_rank, the cut rounds' verdicts), and the
design bundle's report.json carries them (``metrics.M1``, ``metrics.final``, ...: docs/bundle-format.md).
:meth:`PairMetrics.as_dict` gives exactly the report's keys; :meth:`PairMetrics.from_dict` reads them back.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from design.closest_point import ClosestPoint
from design.hausdorff import hausdorff
from design.mesh import Mesh
from design.metrics import e_apx, e_flt, e_iso, e_rgd, flipped_faces, isometry_error
from design.overlap import Overlap, pattern_overlaps
from design.topology import topology


@dataclass(frozen=True, eq=False)
class PairMetrics:
    """The figures of one pair. Distances in model units (``*_rel``: relative to the input's bounding-box
    diagonal), isometry as the relative edge-length mismatch, energies as in the paper (section 2.2).

    Attributes
    ----------
    mean_a_to_b, mean_b_to_a, max_a_to_b, max_b_to_a, diagonal : float
        Directed Hausdorff figures, folded shape (a) to input (b) and back, and the input's diagonal.
    hausdorff_mean, hausdorff_max, hausdorff_mean_rel, hausdorff_max_rel : float
        Symmetric Hausdorff mean and max (design.hausdorff).
    iso_rel_mean, iso_rel_max : float
        Mean and largest relative edge mismatch between the pattern and the folded shape.
    E_flt, E_iso, E_rgd, E_apx : float
        The paper's energies.
    flipped_faces : int
        Pattern faces turned over.
    overlap_area, overlap_ratio : float or None
        The pattern's self-overlap, absolute and as a share of its area; None where it was not checked.
    overlapping_face_pairs : (k, 2) int64 array or None, read-only
        The pattern face pairs that overlap.
    max_vertex_error : float or None
        The largest distance of a folded vertex to the input (the cut loop's tolerance measure), where measured.
    """

    mean_a_to_b: float
    mean_b_to_a: float
    max_a_to_b: float
    max_b_to_a: float
    diagonal: float
    hausdorff_mean: float
    hausdorff_max: float
    hausdorff_mean_rel: float
    hausdorff_max_rel: float
    iso_rel_mean: float
    iso_rel_max: float
    E_flt: float
    E_iso: float
    E_rgd: float
    E_apx: float
    flipped_faces: int
    overlap_area: float | None = None
    overlap_ratio: float | None = None
    overlapping_face_pairs: np.ndarray | None = None
    max_vertex_error: float | None = None

    def __post_init__(self):
        if self.overlapping_face_pairs is not None:
            pairs = np.array(self.overlapping_face_pairs, dtype=np.int64).reshape(-1, 2)
            pairs.setflags(write=False)
            object.__setattr__(self, "overlapping_face_pairs", pairs)

    def foldable(self, tol: float) -> bool:
        """Whether the pair folds as designed: largest edge mismatch within ``tol``, no flipped face."""
        return self.iso_rel_max <= tol and not self.flipped_faces

    @property
    def overlaps(self) -> bool:
        """Whether the pattern was found to overlap itself (False where it was not checked)."""
        return bool(self.overlap_area is not None and self.overlap_area > 0)

    @property
    def overlap_pairs(self) -> np.ndarray:
        """(k, 2) int64: the overlapping face pairs (none where the overlap was not checked)."""
        if self.overlapping_face_pairs is None:
            return np.zeros((0, 2), dtype=np.int64)
        return self.overlapping_face_pairs

    def with_max_vertex_error(self, max_vertex_error: float) -> PairMetrics:
        return replace(self, max_vertex_error=float(max_vertex_error))

    def as_dict(self) -> dict:
        """The report.json form: every field, in order, without the ones that were not measured."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None and f.default is None:
                continue
            out[f.name] = v.tolist() if isinstance(v, np.ndarray) else v
        return out

    @classmethod
    def from_dict(cls, d: dict) -> PairMetrics:
        """The inverse of :meth:`as_dict` (a bundle's report.json ``metrics`` entry)."""
        return cls(**{f.name: d[f.name] for f in fields(cls) if f.name in d})


def pair_metrics(P: np.ndarray, X: np.ndarray, F: np.ndarray, mesh: Mesh, source: np.ndarray,
                 tree: ClosestPoint, samples: int, overlaps: bool = True,
                 overlap: Overlap | None = None) -> PairMetrics:
    """Every figure of the pair (P (n, 2) pattern, X (n, 3) folded shape, faces F) against ``mesh``.

    ``source`` (n,) maps each vertex to the input vertex it comes from (E_apx), ``tree`` is the input's closest-point
    tree, ``samples`` the Hausdorff samples per surface. ``overlaps=False`` skips the pattern's overlap check;
    ``overlap``: the pattern's design.overlap.Overlap when already computed.
    """
    topo = topology(F, len(X))
    iso_mean, iso_max = isometry_error(X, P, F, topo)
    h = hausdorff(X, F, mesh.V, mesh.F, samples=samples, tree_b=tree)
    extra = {}
    if overlaps:
        ov = overlap if overlap is not None else pattern_overlaps(P, F)
        extra = dict(overlap_area=ov.area, overlap_ratio=ov.ratio, overlapping_face_pairs=ov.pairs)
    return PairMetrics(**h.as_dict(), iso_rel_mean=iso_mean, iso_rel_max=iso_max, E_flt=e_flt(X, F, topo),
                       E_iso=e_iso(X, P, F, topo), E_rgd=e_rgd(P, X, F), E_apx=e_apx(X, mesh.V[source]),
                       flipped_faces=int(len(flipped_faces(P, F))), **extra)
