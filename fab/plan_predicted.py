"""The plan's predicted shape: the pattern folded by the angles the printed hinges make, against the design.

Two folds of the pattern (design.refold): by the realized angles (the predicted as-printed shape) and by the
design's own angles (the refold, a check of the folding itself). Each is the spanning-tree fold, or where its
loops disagree the least-squares state; each is placed on the design's folded shape by a best rigid fit and
measured against it (design.hausdorff.grid_hausdorff), and its dihedral angles are compared with the angles it
was folded by.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from design.hausdorff import grid_hausdorff
from design.topology import Topology
from fab.bundle_io import Bundle
from design.refold import Folded, edge_fold_angles, fold_pattern, relax_fold, rigid_align

TREE = "spanning tree"
LEAST_SQUARES = "spanning tree + least squares (loops disagree)"


@dataclass(frozen=True)
class PredictedShape:
    """The predicted as-printed shape (n, 3) mm, aligned to the design's folded shape, and the report's
    ``predicted`` figures (docs/fabrication.md)."""

    vertices: np.ndarray
    report: dict


@dataclass(frozen=True)
class _Fit:
    """One fold placed on the design: vertices (n, 3) mm, its Hausdorff figures, and how well it keeps its angles
    and edge lengths."""

    vertices: np.ndarray
    hausdorff: object  # design.hausdorff.Hausdorff
    angle_residual_rad_rms: float
    angle_residual_rad_max: float
    edge_strain_max: float


def predicted_shape(bundle: Bundle, topo: Topology, hinge_edges: np.ndarray,
                    realized_angle_rad: np.ndarray) -> PredictedShape:
    """Fold the bundle's pattern by the realized hinge angles (k,) rad and by the design's, and measure both
    against the design's folded shape. ``hinge_edges`` (k,): the edge of ``topo`` of each hinge."""
    P, F = bundle.pattern_mm, bundle.faces
    edge_real = np.zeros(len(topo.E))
    edge_real[hinge_edges] = realized_angle_rad
    edge_design = np.zeros(len(topo.E))
    edge_design[hinge_edges] = bundle.hinge_angle_rad
    fold_r = fold_pattern(P, F, edge_real, topo)
    fold_d = fold_pattern(P, F, edge_design, topo)
    used = np.unique(F)
    diag = float(np.linalg.norm(np.ptp(bundle.folded_mm[used], axis=0)))
    tol = 1e-6 * max(diag, 1.0)
    Vr, method_r = _settle(bundle, topo, fold_r, edge_real, 40, tol)
    Vd, method_d = _settle(bundle, topo, fold_d, edge_design, 20, tol)
    real = _fit(bundle, topo, hinge_edges, Vr, edge_real)
    refold = _fit(bundle, topo, hinge_edges, Vd, edge_design)
    h, hd = real.hausdorff, refold.hausdorff
    report = {"hausdorff_max_mm": h.max, "hausdorff_mean_mm": h.mean,
              "hausdorff_max_rel": h.max / diag if diag else 0.0, "diagonal_mm": diag,
              "sampling_resolution_mm": h.resolution,
              "closure_error_max_mm": fold_r.closure_error_max, "method": method_r,
              "angle_residual_rad_rms": real.angle_residual_rad_rms,
              "angle_residual_rad_max": real.angle_residual_rad_max, "edge_strain_max": real.edge_strain_max,
              "design_refold_hausdorff_max_mm": hd.max,
              "design_refold_hausdorff_mean_mm": hd.mean,
              "design_refold_closure_error_max_mm": fold_d.closure_error_max,
              "design_refold_method": method_d,
              "design_refold_angle_residual_rad_max": refold.angle_residual_rad_max,
              # the tree fold by the realized angles must give them back (None: the least-squares state does not)
              "realized_angles_reproduced": (None if fold_r.closure_error_max > tol
                                             else real.angle_residual_rad_max < 1e-6)}
    return PredictedShape(vertices=real.vertices, report=report)


def _settle(bundle: Bundle, topo: Topology, fold: Folded, edge_angle: np.ndarray, iters: int,
            tol: float) -> tuple[np.ndarray, str]:
    """The tree fold, or where its loops disagree by more than ``tol`` mm the least-squares state (rigid panels
    first); and the name of the method."""
    if fold.closure_error_max <= tol:
        return fold.vertices, TREE
    return relax_fold(bundle.pattern_mm, bundle.faces, edge_angle, topo, fold, iters=iters, hinge_weight=0.1), \
        LEAST_SQUARES


def _fit(bundle: Bundle, topo: Topology, hinge_edges: np.ndarray, V: np.ndarray, edge_angle: np.ndarray) -> _Fit:
    F, target = bundle.faces, bundle.folded_mm
    used = np.unique(F)
    A = np.zeros_like(V)
    A[used] = rigid_align(V[used], target[used])
    da = np.angle(np.exp(1j * (edge_fold_angles(V, F, topo)[hinge_edges] - edge_angle[hinge_edges])))
    E, P = topo.E, bundle.pattern_mm
    L0 = np.linalg.norm(P[E[:, 0]] - P[E[:, 1]], axis=1)
    L1 = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)
    strain = np.abs(L1 / np.maximum(L0, 1e-300) - 1)
    return _Fit(vertices=A, hausdorff=grid_hausdorff(A, F, target, F),
                angle_residual_rad_rms=float(np.sqrt(np.mean(da ** 2))) if len(da) else 0.0,
                angle_residual_rad_max=float(np.abs(da).max(initial=0.0)), edge_strain_max=float(strain.max(initial=0.0)))
