"""Anti-aliased rasterization of convex polygons: 8-bit area coverage by supersampling.

Each polygon is filled with ``cv2.fillConvexPoly`` on a canvas ``ss`` times finer than the projector, with
sub-pixel vertex precision (``shift``), and the canvas is area-averaged down with ``cv2.resize(INTER_AREA)``.
OpenCV fills every scanline span inclusively (a square from x = 10 to 30 covers 21 pixels), which widens each
polygon by about half a fine pixel per edge; each edge is moved inward by ``0.5 * max(|nx|, |ny|)`` fine pixels
to cancel that (measured on random triangles: residual bias 0.02 fine pixels per unit perimeter, against 0.49
uncorrected). Work is done in row bands over the polygons' bounding box only, so memory stays small.
"""

from __future__ import annotations

import cv2
import numpy as np

from design.panels import offset_polygons, signed_area

SHIFT = 8  # fixed-point bits for vertices on the fine canvas


def _bias_corrected(fine: np.ndarray, shared: np.ndarray | None = None) -> np.ndarray:
    """Inset polygons on the fine canvas to cancel OpenCV's inclusive span fill (see module doc).

    Edges flagged in ``shared`` (k, n) lie against another filled polygon: they are not moved, so the two
    inclusive fills overlap there and leave no seam (the union's area is unchanged by an internal overlap).
    """
    sgn = np.sign(signed_area(fine))[:, None, None]
    e = np.roll(fine, -1, 1) - fine
    e = e / np.maximum(np.linalg.norm(e, axis=2, keepdims=True), 1e-300)
    nrm = np.stack([-e[..., 1], e[..., 0]], 2) * sgn
    d = 0.5 * np.maximum(np.abs(nrm[..., 0]), np.abs(nrm[..., 1]))
    if shared is not None:
        d = np.where(shared, 0.0, d)
    out, ok = offset_polygons(fine, d)
    return out[ok]


def rasterize(groups, width: int, height: int, ss: int = 4, band_rows: int = 512, erase=()) -> np.ndarray:
    """Area coverage of the union of convex polygons minus the union of ``erase`` polygons, 8-bit (255 = covered).

    Parameters
    ----------
    groups : iterable of (k, n, 2) float arrays of polygons in projector pixel coordinates (x = column, y = row;
        pixel (i, j) covers [j, j+1) x [i, i+1)), or of pairs (polygons, shared) where ``shared`` (k, n) bool flags
        edges that lie against another polygon of the fill (see :func:`_bias_corrected`).
    width, height : image size in pixels.
    ss : supersampling factor per axis (coverage resolution 1/ss^2 of a pixel).
    band_rows : output rows rendered at a time.
    erase : iterable of (k, n, 2) convex polygons cleared after every fill (same coordinates).
    """
    img = np.zeros((height, width), np.uint8)
    def prepared(gs):
        out = []
        for T in gs:
            T, shared = T if isinstance(T, tuple) else (T, None)
            T = np.asarray(T, float)
            if T.size == 0:
                continue
            fine = _bias_corrected(T * ss - 0.5, shared)
            if len(fine):
                out.append(fine)
        return out

    fines = prepared(groups)
    erases = prepared(erase)
    if not fines:
        return img
    lo = np.min([f.reshape(-1, 2).min(0) for f in fines], axis=0)
    hi = np.max([f.reshape(-1, 2).max(0) for f in fines], axis=0)
    c0 = int(np.clip(np.floor((lo[0] + 0.5) / ss) - 1, 0, width))
    c1 = int(np.clip(np.ceil((hi[0] + 0.5) / ss) + 1, 0, width))
    r0 = int(np.clip(np.floor((lo[1] + 0.5) / ss) - 1, 0, height))
    r1 = int(np.clip(np.ceil((hi[1] + 0.5) / ss) + 1, 0, height))
    if c1 <= c0 or r1 <= r0:
        return img
    scale = float(1 << SHIFT)
    for b0 in range(r0, r1, band_rows):
        b1 = min(b0 + band_rows, r1)
        canvas = np.zeros(((b1 - b0) * ss, (c1 - c0) * ss), np.uint8)
        ylo, yhi = b0 * ss - 1, b1 * ss + 1
        for value, polys in [(255, f) for f in fines] + [(0, f) for f in erases]:
            fy = polys[..., 1]
            sel = (fy.max(1) >= ylo) & (fy.min(1) <= yhi)
            if not np.any(sel):
                continue
            P = polys[sel] - np.array([c0 * ss, b0 * ss])
            Pi = np.round(P * scale).astype(np.int32)
            for poly in Pi:
                cv2.fillConvexPoly(canvas, poly, value, cv2.LINE_8, SHIFT)
        img[b0:b1, c0:c1] = cv2.resize(canvas, (c1 - c0, b1 - b0), interpolation=cv2.INTER_AREA)
    return img
