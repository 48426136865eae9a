"""Signed fold angles of the hinges (every interior edge) of a folded shape.

Pattern faces are counter-clockwise seen from +z, the front of the sheet. For a hinge between faces f1 and f2 with
folded normals n1, n2 and the shared edge direction e as it runs in f1:
``angle = atan2(dot(cross(n2, n1), e), dot(n1, n2))``. Positive: valley seen from the front (the panels rise toward
the front side); negative: mountain; 0: flat.

:func:`angle_summary` says how strongly a design folds, next to the input surface's own dihedral angles. Every
edge is a hinge, and the folded shape is only held to the input by distance, so where the surface is not
developable the panels meet it by folding to and fro at neighbouring hinges, far more than the input bends: on the
uncut hemisphere (input dihedrals at most 2.5 degrees) 14 % of the hinges fold by more than 60 degrees, and a
few designs fold hinges by nearly 180 degrees (panels folded onto their neighbours). The Hausdorff figures do not
see this; the calibrated fold law (calibration/) bounds the angles a hinge can make, and fab's plan says which
hinges fall outside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from design.topology import Topology, edge_runs, topology


@dataclass(frozen=True)
class Hinges:
    """Every hinge: its two vertex ids (as the edge runs in its first face), faces, signed angle, length."""

    v0: np.ndarray
    v1: np.ndarray
    f0: np.ndarray
    f1: np.ndarray
    angle_rad: np.ndarray
    length: np.ndarray


def fold_angles(X: np.ndarray, F: np.ndarray, topo: Topology | None = None) -> Hinges:
    """Hinges of the folded shape X (n, 3) with faces F, in the order of their edges in ``topo`` (the topology
    of F, built when not given); the sign convention is in the module docstring."""
    topo = topo or topology(F, len(X))
    inner = np.flatnonzero(topo.EF[:, 1] >= 0)
    f1, f2 = topo.EF[inner, 0], topo.EF[inner, 1]
    a, b = edge_runs(F, topo)[inner].T
    T = X[F]
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    e = X[b] - X[a]
    length = np.linalg.norm(e, axis=1)
    e /= np.maximum(length, 1e-300)[:, None]
    n1, n2 = n[f1], n[f2]
    ang = np.arctan2((np.cross(n2, n1) * e).sum(1), (n1 * n2).sum(1))
    return Hinges(v0=a, v1=b, f0=f1, f1=f2, angle_rad=ang, length=length)


def angle_summary(angle_rad: np.ndarray) -> dict:
    """How much the hinges fold: count, |angle| median, 90th and 99th percentiles and largest (radians), and the
    share of hinges folding by more than 60 and 90 degrees."""
    a = np.abs(np.asarray(angle_rad, dtype=np.float64))
    if not len(a):
        return dict(count=0)
    p50, p90, p99 = np.percentile(a, [50, 90, 99])
    return dict(count=int(len(a)), abs_median_rad=float(p50), abs_p90_rad=float(p90), abs_p99_rad=float(p99),
                abs_max_rad=float(a.max()), share_above_60deg=float(np.mean(a > np.pi / 3)),
                share_above_90deg=float(np.mean(a > np.pi / 2)))
