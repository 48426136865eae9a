"""Panels: the faces a printed sheet holds together without a gap, and whether each keeps solid material.

A printed hinge is a gap of bare film as wide as its fold needs (calibration.widths); a rigid hinge has no gap,
so the faces joined across rigid hinges print as one flat panel. Each face keeps the part of it that lies at
least half a gap's width from each of its hinge edges (:func:`offset_polygons` moves those edges inward; a face
every point of which lies inside some gap keeps nothing, and its area is bare film, as its hinges want). A panel
*vanishes* when none of its faces keeps a point that is ``margin_mm`` clear of every gap: a panel narrower than
its hinges cannot carry them.

fab.plan counts the vanished panels of a job and fab.masks draws the faces' kept parts; the hinge selection of
design.printable makes a vanished panel's smallest fold rigid, so that the panel joins its neighbour.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from design.topology import Topology


def signed_area(T: np.ndarray) -> np.ndarray:
    """Signed area (k,) of polygons ``T`` (k, n, 2) (positive = counter-clockwise in a y-up frame)."""
    x, y = T[..., 0], T[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, -1) - np.roll(x, -1, -1) * y, axis=-1)


def offset_polygons(T: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Move each edge of convex polygons inward by its own distance.

    Parameters
    ----------
    T : (k, n, 2) float64 convex polygons, either orientation; edge i runs from vertex i to vertex i+1.
    d : (k, n) float64 inward distance of each edge (same units as ``T``), or a scalar.

    Returns
    -------
    (k, n, 2) the offset polygons (vertex i = intersection of offset edges i-1 and i), and (k,) bool: True where
    the polygon survived (kept its orientation; False where the offsets consumed it).
    """
    T = np.asarray(T, float)
    d = np.broadcast_to(np.asarray(d, float), T.shape[:2])
    sgn = np.sign(signed_area(T))[:, None, None]
    e = np.roll(T, -1, 1) - T
    e = e / np.maximum(np.linalg.norm(e, axis=2, keepdims=True), 1e-300)
    nrm = np.stack([-e[..., 1], e[..., 0]], 2) * sgn  # inward unit normal
    c = np.einsum("kni,kni->kn", nrm, T) + d
    n0, c0 = np.roll(nrm, 1, 1), np.roll(c, 1, 1)
    det = n0[..., 0] * nrm[..., 1] - n0[..., 1] * nrm[..., 0]
    det = np.where(np.abs(det) < 1e-12, 1e-12, det)
    x = (c0 * nrm[..., 1] - c * n0[..., 1]) / det
    y = (n0[..., 0] * c - nrm[..., 0] * c0) / det
    out = np.stack([x, y], 2)
    # consumed polygons turn inside out: an edge reverses (a uniform over-offset of a triangle is a rotation by
    # 180 degrees, which keeps the orientation, so the area's sign alone would not show it)
    ok = np.all(np.einsum("kni,kni->kn", np.roll(out, -1, 1) - out, e) > 0, axis=1)
    # degenerate input (zero area, repeated vertices) has no inside to offset
    span = np.abs(T).max(axis=(1, 2)) + 1.0
    ok &= (np.abs(signed_area(T)) > 1e-12 * span ** 2) & np.all(np.abs(out) < 1e6 * span[:, None, None], axis=(1, 2))
    return out, ok



@dataclass(frozen=True)
class PanelCheck:
    """The panels of a pattern and what each keeps (module docstring).

    Attributes
    ----------
    face_panel : (m,) int64, the panel of each face (faces joined across rigid interior edges share one).
    face_ok : (m,) bool, the face keeps a point ``margin_mm`` clear of its hinge gaps.
    panel_ok : (k,) bool, some face of the panel does.
    """

    face_panel: np.ndarray
    face_ok: np.ndarray
    panel_ok: np.ndarray

    @property
    def vanished(self) -> np.ndarray:
        """(v,) the panels that keep nothing, in increasing order."""
        return np.flatnonzero(~self.panel_ok)

    def faces_of(self, panel: int) -> np.ndarray:
        return np.flatnonzero(self.face_panel == panel)


def panel_ids(F: np.ndarray, topo: Topology, gap_edge: np.ndarray) -> np.ndarray:
    """(m,) the panel of each face: the faces joined across interior edges without a gap (``gap_edge`` (E,)
    bool is False) are one panel; panels are numbered by their first face."""
    m = len(F)
    inner = (topo.EF[:, 1] >= 0) & ~np.asarray(gap_edge, dtype=bool)
    a, b = topo.EF[inner, 0], topo.EF[inner, 1]
    graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(m, m))
    _, label = connected_components(graph, directed=False)
    first = np.full(label.max(initial=-1) + 1, m, dtype=np.int64)
    np.minimum.at(first, label, np.arange(m))
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[label].astype(np.int64)


def check_panels(P: np.ndarray, F: np.ndarray, topo: Topology, half_width: np.ndarray,
                 margin_mm: float = 0.0) -> PanelCheck:
    """Which panels of the pattern ``P`` (n, 2) keep solid material (module docstring).

    Parameters
    ----------
    P : (n, 2) pattern vertices, in the units of ``half_width`` (fab: build-plane mm).
    F : (m, 3) faces; topo : their topology.
    half_width : (E,) half the gap of each edge (0: rigid, or a boundary without clearance).
    margin_mm : the solid material must be this far clear of every gap (same units).
    """
    half = np.asarray(half_width, dtype=np.float64)
    gap = half > 0
    d = np.where(gap, half + margin_mm, 0.0)[topo.FE]
    _, face_ok = offset_polygons(np.asarray(P, dtype=np.float64)[:, :2][F], d)
    face_panel = panel_ids(F, topo, gap)
    panel_ok = np.bincount(face_panel, weights=face_ok.astype(float), minlength=face_panel.max(initial=-1) + 1) > 0
    return PanelCheck(face_panel=face_panel, face_ok=face_ok, panel_ok=panel_ok)
