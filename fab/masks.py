"""Mask images for every layer: body panels, constraining strips, registration fiducials, the back side mirrored.

Coordinates: the *build plane* in millimetres, ``u`` along projector columns (rightwards), ``v`` along rows
(downwards), origin at the image's top-left corner, seen from the projector, i.e. looking at the side of the film
being printed. A mask pixel (row i, column j) covers u in [j, j+1) * pitch_x, v in [i, i+1) * pitch_y.

- Body mask (both sides): each face of the pattern with every hinge edge moved inward by half that hinge's
  realized width; rigid edges (and the boundary) stay put, so rigidly joined panels print as one piece. Then the
  gap of every hinge (the points within half its width of the hinge segment) is cleared: where a rigid edge meets
  a hinge at a vertex, the face beyond the rigid edge would otherwise keep a sliver reaching into the gap.
- Constraining mask of a side: a strip over each hinge whose fold goes to the *other* side, the gap plus
  ``constraining_margin_mm`` on each side. A valley (angle > 0, panels rise toward the front) must shrink on the
  front, so its strip is on the back; a mountain's strip is on the front.
- Back side: the film is turned over about the flip axis (the image's vertical or horizontal centre line), so
  every back-side feature is rendered at its mirror image about that line: after the flip it lies on top of its
  front-side partner.
- Fiducials: three discs at three corners of the pattern's box (an L, so a wrong flip shows), on every layer.
- The projector's own mirror flags are applied last, to the finished image.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fab.raster import offset_polygons, rasterize


@dataclass(frozen=True)
class MaskGeometry:
    """Everything the mask renderer needs, in build-plane millimetres (front side, before mirroring).

    Attributes
    ----------
    panels : (m, 3, 2) shrunk body panels (faces whose offsets consumed them are dropped).
    panel_ok : (m,) bool, False for consumed faces.
    strips_front, strips_back : (k, 4, 2) constraining strips.
    gaps : (k, 4, 2) the hinge gaps (cleared from the body masks).
    fiducials : (3, 2) disc centres; ``fiducial_radius_mm``.
    """

    panels: np.ndarray
    panel_ok: np.ndarray
    strips_front: np.ndarray
    strips_back: np.ndarray
    fiducials: np.ndarray
    fiducial_radius_mm: float
    gaps: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 2)))
    panel_shared: np.ndarray | None = None  # (m, 3) bool: edge k of face f is joined rigidly to a printed panel


def shrunk_panels(Q: np.ndarray, F: np.ndarray, face_edges: np.ndarray, edge_half_width: np.ndarray):
    """Each face with its edges moved inward by ``edge_half_width`` of the edge (0 = rigid or boundary).

    Parameters
    ----------
    Q : (n, 2) build-plane vertices (mm). F : (m, 3) faces. face_edges : (m, 3) edge id of edge F[f,k]->F[f,k+1].
    edge_half_width : (E,) half the realized hinge width of each edge (mm), 0 where rigid.

    Returns
    -------
    (m, 3, 2) panels and (m,) bool, False where the offsets consumed the face.
    """
    return offset_polygons(Q[F], edge_half_width[face_edges])


def hinge_strips(Q: np.ndarray, edges: np.ndarray, half_width: np.ndarray) -> np.ndarray:
    """Rectangles (k, 4, 2) centred on each edge (k, 2 vertex ids), ``half_width`` (k,) to each side."""
    a, b = Q[edges[:, 0]], Q[edges[:, 1]]
    t = b - a
    t = t / np.linalg.norm(t, axis=1, keepdims=True)
    n = np.stack([-t[:, 1], t[:, 0]], 1) * half_width[:, None]
    return np.stack([a - n, b - n, b + n, a + n], 1)


def disc(center: np.ndarray, radius: float, n: int = 96) -> np.ndarray:
    """A regular n-gon (1, n, 2) with the same area as the disc of ``radius`` (so the cured area is right)."""
    r = radius * np.sqrt(2 * np.pi / (n * np.sin(2 * np.pi / n)))
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return (np.asarray(center)[None, :] + r * np.stack([np.cos(t), np.sin(t)], 1))[None]


def fiducial_centres(box_lo: np.ndarray, box_hi: np.ndarray) -> np.ndarray:
    """Three corners of a box (top-left, top-right, bottom-left in the build plane): an L, chiral under a flip."""
    return np.array([[box_lo[0], box_lo[1]], [box_hi[0], box_lo[1]], [box_lo[0], box_hi[1]]])


def mirror(P: np.ndarray, axis: str, image_mm: tuple[float, float]) -> np.ndarray:
    """Mirror build-plane points about the image's centre line (``vertical``: u -> W - u; ``horizontal``: v)."""
    P = np.array(P, float, copy=True)
    if axis == "vertical":
        P[..., 0] = image_mm[0] - P[..., 0]
    else:
        P[..., 1] = image_mm[1] - P[..., 1]
    return P


def render(groups_mm, width_px: int, height_px: int, pitch_mm: tuple[float, float], ss: int,
           mirror_x: bool = False, mirror_y: bool = False, erase_mm=()) -> np.ndarray:
    """Rasterize polygon groups given in build-plane mm (minus ``erase_mm``); then apply the mirror flags."""
    scale = np.array([1.0 / pitch_mm[0], 1.0 / pitch_mm[1]])

    def scaled(g):
        return (np.asarray(g[0]) * scale, g[1]) if isinstance(g, tuple) else np.asarray(g) * scale

    groups_mm = [g for g in groups_mm if len(g[0] if isinstance(g, tuple) else g)]
    img = rasterize([scaled(g) for g in groups_mm], width_px, height_px, ss,
                    erase=[np.asarray(g) * scale for g in erase_mm if len(g)])
    if mirror_x:
        img = img[:, ::-1]
    if mirror_y:
        img = img[::-1, :]
    return np.ascontiguousarray(img)


def render_layers(geom: MaskGeometry, width_px: int, height_px: int, pitch_mm: tuple[float, float], ss: int,
                  flip_axis: str, mirror_x: bool = False, mirror_y: bool = False) -> dict[str, np.ndarray]:
    """The four distinct masks: ``body_front``, ``constraining_front``, ``body_back``, ``constraining_back``."""
    image_mm = (width_px * pitch_mm[0], height_px * pitch_mm[1])
    fid = np.concatenate([disc(c, geom.fiducial_radius_mm) for c in geom.fiducials])
    panels = geom.panels[geom.panel_ok]
    if geom.panel_shared is not None:
        panels = (panels, geom.panel_shared[geom.panel_ok])
    front = {"body_front": [panels, fid], "constraining_front": [geom.strips_front, fid]}
    back = {"body_back": [panels, fid], "constraining_back": [geom.strips_back, fid]}
    out = {}
    for name, groups in {**front, **back}.items():
        erase = [geom.gaps] if name.startswith("body") else []
        if name.endswith("back"):
            groups = [(mirror(g[0], flip_axis, image_mm), g[1]) if isinstance(g, tuple) else
                      mirror(g, flip_axis, image_mm) for g in groups]
            erase = [mirror(g, flip_axis, image_mm) for g in erase]
        out[name] = render(groups, width_px, height_px, pitch_mm, ss, mirror_x, mirror_y, erase)
    return {k: out[k] for k in ("body_front", "constraining_front", "body_back", "constraining_back")}


def pitch_along(normal: np.ndarray, pitch_mm: tuple[float, float]) -> np.ndarray:
    """Millimetres per pixel along unit directions ``normal`` (k, 2) on a grid of pitch (px, py) mm."""
    return 1.0 / np.hypot(normal[:, 0] / pitch_mm[0], normal[:, 1] / pitch_mm[1])


def _inside(pts: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Points (..., 2) inside triangles (..., 3, 2) of either orientation (broadcast)."""
    d = []
    for i in range(3):
        a, b = tri[..., i, :], tri[..., (i + 1) % 3, :]
        d.append((b[..., 0] - a[..., 0]) * (pts[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (pts[..., 0] - a[..., 0]))
    d = np.stack(d, -1)
    return np.all(d >= 0, -1) | np.all(d <= 0, -1)


def measure_gaps(img: np.ndarray, Q: np.ndarray, edges: np.ndarray, expected_mm: np.ndarray,
                 pitch_mm: tuple[float, float], along=(0.3, 0.7), n_profiles: int = 5, step_px: float = 0.1,
                 panels: np.ndarray | None = None, obstacles: np.ndarray | None = None,
                 obstacle_ids: np.ndarray | None = None):
    """Measure each hinge gap from the mask's gray profile across it (front-side, unmirrored mask).

    The uncured amount ``1 - I/255`` is integrated along the edge normal over a window of the expected width
    plus 2.5 pixels each side, at ``n_profiles`` stations between ``along`` fractions of the edge, and averaged.
    With ``panels`` (k, 2, 3, 2), the two shrunk panels beside each hinge, a station counts only where the window
    ends inside them (so a neighbouring gap or a vanished panel cannot enter the profile); a hinge with no such
    station measures NaN.

    Returns measured widths (k,) in mm and the pitch along each normal (k,) in mm.
    """
    a, b = Q[edges[:, 0]], Q[edges[:, 1]]
    t = b - a
    t = t / np.linalg.norm(t, axis=1, keepdims=True)
    n = np.stack([-t[:, 1], t[:, 0]], 1)
    p_n = pitch_along(n, pitch_mm)
    half = expected_mm / 2 + 2.5 * p_n
    s = np.linspace(-1, 1, 1 + int(2 * (half / p_n).max() / step_px))
    fr = np.linspace(along[0], along[1], n_profiles)
    out = np.full(len(edges), np.nan)
    if panels is not None:  # stations must stay 1.5 pixels clear of the panels' other edges (bilinear reach)
        shrunk, alive = offset_polygons(panels.reshape(-1, 3, 2), 1.5 * max(pitch_mm))
        shrunk[~alive] = np.nan
        panels = shrunk.reshape(panels.shape)
    if obstacles is not None and len(obstacles):
        from scipy.spatial import cKDTree

        grown, _ = offset_polygons(obstacles, -1.5 * max(pitch_mm))
        ocen = grown.mean(1)
        orad = np.linalg.norm(grown - ocen[:, None], axis=2).max(1)
        otree, orad_max = cKDTree(ocen), float(orad.max())
    img_f = img.astype(np.float64) / 255.0
    H, W = img.shape
    for k in range(len(edges)):
        st = a[k] + fr[:, None] * (b[k] - a[k])
        if panels is not None:
            good = np.ones(len(st), bool)
            for sign in (-1, 1):
                for dist in (expected_mm[k] / 2 + 1.6 * p_n[k], half[k] + 1e-3 * p_n[k]):
                    q = st + sign * dist * n[k]
                    good &= _inside(q[:, None, :], panels[k][None]).any(1)
            if obstacles is not None and len(obstacles):
                seg = st[:, None, :] + np.linspace(-1, 1, 9)[None, :, None] * half[k] * n[k]
                near = otree.query_ball_point(seg.reshape(-1, 2), orad_max)
                cands = np.unique(np.concatenate([np.asarray(c, int) for c in near]))
                cands = cands[obstacle_ids[cands] != k] if obstacle_ids is not None else cands
                if len(cands):
                    # a quad is two triangles; a hit on either kills the station
                    quads = grown[cands]
                    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
                    hit = _inside(seg[:, :, None, :], tris[None, None]).any(axis=(1, 2))
                    good &= ~hit
            st = st[good]
            if len(st) == 0:
                continue
        pts = st[:, None, :] + (s[None, :, None] * half[k]) * n[k]
        x = pts[..., 0] / pitch_mm[0] - 0.5
        y = pts[..., 1] / pitch_mm[1] - 0.5
        x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
        fx, fy = x - x0, y - y0
        x0, y0 = np.clip(x0, 0, W - 2), np.clip(y0, 0, H - 2)
        v = (img_f[y0, x0] * (1 - fx) * (1 - fy) + img_f[y0, x0 + 1] * fx * (1 - fy)
             + img_f[y0 + 1, x0] * (1 - fx) * fy + img_f[y0 + 1, x0 + 1] * fx * fy)
        ds = (s[1] - s[0]) * half[k]
        out[k] = np.mean(np.sum(1 - v, axis=1) * ds)
    return out, p_n
